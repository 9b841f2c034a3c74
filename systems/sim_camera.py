"""The simulated camera: a Drake RgbdSensor rendered by RenderEngineVtk, sampled at the camera's frame rate.

Built by hand rather than with ``ApplyCameraConfig``, which also adds LCM publishers: nothing here talks
LCM. Drake's camera frame is x right, y down, z forward, the convention of ``ckm_drake.servo``.
"""

import dataclasses

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from ckm_drake.declared import param
from ckm_drake.servo import CameraIntrinsics
from systems.camera_sampler import CameraSampler
from systems.d435i_depth import D435iDepth
from systems.image_noise import ImageNoise
from systems.windowed_camera import WindowedCamera

RENDERER = "ckm_vtk"


@dataclasses.dataclass
class SimCameraConfig:
    """A simulated camera: D435i-like colour stream by default."""

    width: int = param(640, unit="px", range=(16, 1920))
    height: int = param(480, unit="px", range=(16, 1200))
    fx: float = param(615.0, unit="px", range=(10.0, 10000.0))
    fy: float = param(615.0, unit="px", range=(10.0, 10000.0))
    cx: float = 320.0
    cy: float = 240.0
    """Principal point in Drake's convention, where pixel (0, 0) spans [0, 1) x [0, 1)."""
    fps: float = param(30.0, unit="Hz", range=(1.0, 240.0))
    noise_std: float = param(0.0, unit="levels", range=(0.0, 100.0))
    """Gaussian pixel noise [intensity levels]."""
    seed: int = param(0, unit="", range=(0, 4294967295))
    parent_frame: str = "world"
    """'world' (eye-to-hand) or a plant frame such as 'camera' on the tip (eye-in-hand)."""
    xyz: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Position of the camera in its parent frame [m]."""
    rpy_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Roll, pitch, yaw of the camera in its parent frame [deg]."""
    near: float = param(0.02, unit="m", range=(0.001, 1.0))
    far: float = param(5.0, unit="m", range=(0.01, 100.0))
    depth: bool = False
    """Also give the D435i's depth stream, aligned with colour (``systems/d435i_depth.py``)."""
    depth_min_range: float = param(0.28, unit="m", range=(0.0, 1.0))
    """No depth closer than this [m]: the D435i's Min-Z at its full 1280 x 720 depth resolution (Intel quotes
    about 0.28 m; lower resolutions reach closer, about 0.17 m at 848 x 480)."""
    depth_max_range: float = param(3.0, unit="m", range=(0.1, 20.0))
    depth_fx: float = param(0.0, unit="px", range=(0.0, 10000.0), note="0: fx")
    """Focal length of the depth stream before alignment [px], which sets its noise (0: the colour
    stream's fx); a D435i's depth at 848 x 480 has about 420, at 424 x 240 about 220."""
    render_window: list[float] = dataclasses.field(default_factory=list)
    """[x0, y0, x1, y1] px, containing the principal point: a fixed camera (parent 'world', colour only)
    renders only this window again each frame while what moves in the scene (the station's
    ``moving_points``) is inside it, the whole frame otherwise (``systems/windowed_camera.py``); [] for
    whole frames always."""

    def intrinsics(self) -> CameraIntrinsics:
        """The intrinsics in the detectors' convention (OpenCV's: pixel (0, 0) is centred at (0, 0))."""
        return CameraIntrinsics(self.width, self.height, self.fx, self.fy, self.cx - 0.5, self.cy - 0.5)

    def X_PC(self) -> RigidTransform:
        return RigidTransform(RollPitchYaw(np.radians(self.rpy_deg)), self.xyz)


def add_sim_camera(
    builder: DiagramBuilder, plant, scene_graph, config: SimCameraConfig, name: str = "camera0",
    moving_points=None,
):  # fmt: skip
    """Adds the camera (and a VTK renderer if the scene graph has none); returns (rgb port, time port), and
    with ``config.depth`` the depth port as a third. With ``config.render_window``, ``moving_points`` is
    the output port of the world positions of what moves in view (3 numbers each)."""
    if not config.fps > 0:
        raise ValueError(f"SimCameraConfig.fps = {config.fps}; allowed: > 0")
    config.intrinsics()  # validates the intrinsics
    if not scene_graph.HasRenderer(RENDERER):
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
    info = CameraInfo(config.width, config.height, config.fx, config.fy, config.cx, config.cy)
    core = RenderCameraCore(RENDERER, info, ClippingRange(config.near, config.far), RigidTransform())
    parent = (
        plant.GetFrameByName(config.parent_frame) if config.parent_frame != "world" else plant.world_frame()
    )
    body_id = plant.GetBodyFrameIdOrThrow(parent.body().index())
    X_BC = parent.GetFixedPoseInBodyFrame() @ config.X_PC()
    sensor = RgbdSensor(
        body_id,
        X_BC,
        ColorRenderCamera(core, False),
        DepthRenderCamera(core, DepthRange(config.near, config.far)),
    )
    sensor = builder.AddNamedSystem(f"{name}.sensor", sensor)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    if config.render_window:
        if moving_points is None or config.parent_frame != "world" or config.depth:
            raise ValueError(
                f"camera.render_window = {config.render_window}; allowed: [] here (it needs a fixed camera, "
                "no depth, and a scene that says what moves)"
            )
        windowed = builder.AddNamedSystem(
            f"{name}.windowed",
            WindowedCamera(
                ColorRenderCamera(core, False), body_id, X_BC, 1.0 / config.fps, config.render_window,
                num_points=moving_points.size() // 3,
            ),
        )  # fmt: skip
        builder.Connect(scene_graph.get_query_output_port(), windowed.GetInputPort("query_object"))
        builder.Connect(moving_points, windowed.GetInputPort("moving_points"))
        rgb, stamp = windowed.GetOutputPort("rgb_image"), windowed.GetOutputPort("image_time")
    else:
        sampler = builder.AddNamedSystem(f"{name}.sampler", CameraSampler(1.0 / config.fps))
        builder.Connect(sensor.color_image_output_port(), sampler.GetInputPort("rgb_image"))
        rgb, stamp = sampler.GetOutputPort("rgb_image"), sampler.GetOutputPort("image_time")
    if config.noise_std > 0:
        noise = builder.AddNamedSystem(f"{name}.noise", ImageNoise(config.noise_std, config.seed))
        builder.Connect(rgb, noise.GetInputPort("rgb_image"))
        builder.Connect(stamp, noise.GetInputPort("image_time"))
        rgb = noise.GetOutputPort("rgb_image")
    if not config.depth:
        return rgb, stamp
    depth = builder.AddNamedSystem(
        f"{name}.depth",
        D435iDepth(
            1.0 / config.fps,
            config.depth_fx or config.fx,
            min_range=config.depth_min_range,
            max_range=config.depth_max_range,
            seed=config.seed,
        ),
    )
    builder.Connect(sensor.depth_image_32F_output_port(), depth.GetInputPort("depth_image"))
    return rgb, stamp, depth.GetOutputPort("depth_image")
