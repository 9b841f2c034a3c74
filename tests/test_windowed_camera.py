"""The windowed camera gives the same images as a whole-frame RgbdSensor: rendered again only where the
scene moves, whole frames where it moves out of the window, and a whole-frame check that catches a scene
that moves where it was not said to."""

import warnings

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.experiments.heart.experiment import camera_config, screen_height
from diagrams.experiments.heart.scenario import load_scenario
from diagrams.experiments.heart.scene import screen_hides_below
from systems.sim_camera import SimCameraConfig, add_sim_camera
from systems.windowed_camera import window_camera


class _Position(LeafSystem):
    """The world position of a body (what moves, for the windowed camera)."""

    def __init__(self, plant, body):
        super().__init__()
        self._index = int(body.index())
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort(
            "p_WB", 3, lambda c, o: o.SetFromVector(self._poses.Eval(c)[self._index].translation())
        )


def _scene(speed: float, declare_motion: bool, start: float = -0.06):
    """A grey floor and a red ball rolling along x at ``speed`` [m/s], seen from 0.3 m above by the same
    camera twice: whole frames (camera1) and windowed around the image centre (camera0)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    plant.mutable_gravity_field().set_gravity_vector([0, 0, 0])
    plant.RegisterVisualGeometry(plant.world_body(), RigidTransform([0, 0, -0.005]), Box(1, 1, 0.01), "floor",
                                 np.array([0.6, 0.6, 0.6, 1.0]))  # fmt: skip
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(0.1, 0.01))
    plant.RegisterVisualGeometry(
        ball, RigidTransform(), Sphere(0.008), "ball", np.array([1.0, 0.1, 0.1, 1.0])
    )
    slide = plant.AddJoint(PrismaticJoint("slide", plant.world_frame(), ball.body_frame(), [1, 0, 0]))
    plant.Finalize()
    cam = SimCameraConfig(width=160, height=120, fx=150, fy=150, cx=80, cy=60, fps=20, xyz=[0, 0, 0.3],
                          rpy_deg=[180, 0, 0])  # fmt: skip
    position = builder.AddSystem(_Position(plant, ball))
    builder.Connect(plant.get_body_poses_output_port(), position.get_input_port())
    moving = position.get_output_port()
    if not declare_motion:
        moving = builder.AddSystem(ConstantVectorSource(np.full(3, np.nan))).get_output_port()
    windowed = cam.__class__(**{**cam.__dict__, "render_window": [40, 30, 120, 90]})
    rgb0, _ = add_sim_camera(builder, plant, scene_graph, windowed, "camera0", moving)
    rgb1, _ = add_sim_camera(builder, plant, scene_graph, cam, "camera1")
    for name, port in (("windowed", rgb0), ("whole", rgb1)):
        builder.ExportOutput(port, name)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    slide.set_translation(plant_context, start)
    slide.set_translation_rate(plant_context, speed)
    windowed_system = diagram.GetSubsystemByName("camera0.windowed")
    return simulator, diagram, windowed_system


def _frames(simulator, diagram, windowed, end: float):
    context = simulator.get_mutable_context()
    out = []
    for t in np.arange(0.06, end, 0.05):  # 20 fps: one check between frames
        simulator.AdvanceTo(t)
        a = diagram.GetOutputPort("windowed").Eval(context).data.copy()
        b = diagram.GetOutputPort("whole").Eval(context).data.copy()
        full = windowed.GetOutputPort("full_frames").Eval(windowed.GetMyContextFromRoot(context))[0]
        out.append((a, b, full))
    return out


def test_the_window_gives_the_whole_frames_images_and_renders_whole_frames_where_it_must():
    simulator, diagram, windowed = _scene(speed=0.05, declare_motion=True)
    frames = _frames(simulator, diagram, windowed, 3.0)  # the ball crosses the window and leaves it
    for a, b, _ in frames:
        np.testing.assert_array_equal(a, b)
    moved = [np.abs(frames[k][1].astype(int) - frames[k - 1][1].astype(int)).max() for k in range(1, 8)]
    assert min(moved) > 50  # the ball moves from frame to frame: the window is rendered again
    full = [f for *_, f in frames]
    # The first frame whole; then, while the ball is in the window, whole frames only for the check once a
    # second; once it leaves (x > 0.064 m, after 2.5 s), every frame whole.
    assert full[0] == 1 and full[20] - full[0] <= 3
    assert full[-1] - full[-4] == 3


def test_a_scene_that_moves_outside_what_it_declared_is_caught_and_rendered_whole():
    # Left of the window at first (x = -0.12 m, u = 20 px), said to be still: the window alone misses it.
    simulator, diagram, windowed = _scene(speed=0.05, declare_motion=False, start=-0.12)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        frames = _frames(simulator, diagram, windowed, 2.0)
    assert any("changed outside the window" in str(w.message) for w in caught)
    check = 20  # the first check, at 1 s: from it on, whole frames, the same images
    assert any(not np.array_equal(a, b) for a, b, _ in frames[:check])  # before it, the ball was missed
    for a, b, _ in frames[check:]:
        np.testing.assert_array_equal(a, b)


def test_a_window_camera_renders_exactly_its_pixels_and_refuses_a_window_without_the_principal_point():
    from pydrake.geometry import ClippingRange, ColorRenderCamera, RenderCameraCore
    from pydrake.systems.sensors import CameraInfo

    core = RenderCameraCore(
        "r", CameraInfo(160, 120, 150, 150, 80, 60), ClippingRange(0.01, 5), RigidTransform()
    )
    small = window_camera(ColorRenderCamera(core), (40, 30, 120, 90)).core().intrinsics()
    assert (small.width(), small.height(), small.center_x(), small.center_y()) == (80, 60, 40, 30)
    assert small.focal_x() == 150
    with pytest.raises(ValueError, match="must contain the principal point"):
        window_camera(ColorRenderCamera(core), (90, 30, 150, 90))


def test_the_screen_hides_the_robot_only_where_every_ray_meets_it():
    scenario = load_scenario()
    height = screen_height(scenario)
    assert screen_hides_below(camera_config(scenario, 0), height)
    far = load_scenario(text="{camera_to_screen: 1.5}")  # its view is wider than the 0.6 m screen
    assert not screen_hides_below(camera_config(far, 0), screen_height(far))
    tilted = load_scenario(text="{camera: {rpy_deg: [120.0, 0.0, 0.0]}}")
    assert not screen_hides_below(camera_config(tilted, 0), screen_height(tilted))
