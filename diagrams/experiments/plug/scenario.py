"""Every setting of the eye-in-hand unplug / plug-in experiment, loaded from YAML and checked first.

Assumptions where the paper is silent (they are settings): a NEMA 1-15 receptacle on a wall in front of
the robot, facing it (-x), its face 0.37 m ahead of the base axis and 0.52 m up. With the jaws level this
robot's workspace is a region about 0.1 m deep, and the sag under its 0.18 kg of tools takes some of it:
with the face at 0.41 m or more, the sagged robot reached its cables' travel limits before full insertion
(measured in simulated trials). The start has the jaws square to the wall as far in front of it as the
robot reaches there, 0.13 m (the paper started about 0.5 m away with its own layout). A worn power strip's
3 N of retention; the gripper's capture and delay in ``GripperParams``.
"""

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from ckm_drake.declared import param
from ckm_drake.params import RobotParams
from ckm_drake.plant import PlantParams
from ckm_drake.socket_plug import SocketParams
from diagrams.checks import check_rig
from diagrams.scenario_yaml import load_typed
from diagrams.stations import StationConfig
from systems.pneumatic_gripper import GripperParams
from systems.sim_camera import SimCameraConfig

TASKS = ("unplug", "plugin")
SCENARIOS = Path(__file__).parents[2] / "scenarios"
DEFAULT_MODEL = Path(__file__).parents[3] / "ckm_drake" / "models" / "socket_plug" / "model.onnx"
"""The shipped socket/plug detector."""


def _camera() -> SimCameraConfig:
    # The depth stream at 424 x 240 (aligned to colour): Min-Z about 0.105 m, and the noise of its focal
    # length; at 848 x 480 (0.19 m) or 1280 x 720 (0.28 m) it would see nothing from the start on.
    return SimCameraConfig(
        noise_std=2.0, parent_frame="camera", depth=True, depth_min_range=0.11, depth_fx=220.0
    )


def _robot() -> RobotParams:
    robot = RobotParams()
    robot.tools.camera.rpy_deg = [0.0, -10.0, 0.0]  # toed in 10 degrees: the jaws' target stays in view
    robot.physical.payload_mass, robot.physical.payload_offset = 0.18, 0.03  # D435i, gripper and bracket
    return robot


@dataclasses.dataclass
class PlugScenario:
    """Every setting of an unplug / plug-in trial (load from YAML with :func:`load_scenario`)."""

    station: StationConfig = dataclasses.field(default_factory=StationConfig)
    robot: RobotParams = dataclasses.field(default_factory=_robot)
    plant: PlantParams = dataclasses.field(default_factory=PlantParams)
    camera: SimCameraConfig = dataclasses.field(default_factory=_camera)
    socket: SocketParams = dataclasses.field(default_factory=SocketParams)
    gripper: GripperParams = dataclasses.field(default_factory=GripperParams)
    socket_xyz: list[float] = dataclasses.field(default_factory=lambda: [0.37, 0.0, 0.52])
    """The receptacle's face centre in the robot's base frame [m]; it faces -x (towards the robot)."""
    socket_jitter: list[float] = param(factory=lambda: [0.005, 0.01, 0.01], unit="m", range=(0.0, 0.05))
    """Per trial, the socket moves uniformly within +/- these along x, y, z [m]."""
    socket_jitter_deg: float = param(3.0, unit="deg", range=(0.0, 10.0))
    """Per trial, the socket turns uniformly within +/- this about each axis [deg]."""
    start_distance: float = param(0.30, unit="m", range=(0.1, 0.6))
    """The jaws' distance in front of the socket at the start [m], or the farthest the robot reaches short
    of it (about 0.13 m for the defaults)."""
    start_jitter: float = param(0.3, unit="1/m", range=(0.0, 2.0))
    """Per trial, each bending coordinate of the start moves within +/- this from the pose that looks
    straight at the nominal socket [1/m] (0.3/m turns a module by about 3 degrees)."""
    grasp_jitter: float = param(1e-3, unit="m", range=(0.0, 0.005))
    """Plug-in: the plug sits in the jaws off by up to this [m] along the pads (x) and the approach (z), and
    pivoted about the jaws' closing axis (y) by up to ``grasp_jitter_deg``: parallel jaws centre it along y
    and square its sides about x and z."""
    grasp_jitter_deg: float = param(2.0, unit="deg", range=(0.0, 10.0))
    retention_force: float = param(3.0, unit="N", range=(0.0, 70.0))
    """The receptacle's hold on the blades, against withdrawal and insertion [N] (UL 498: 13-67 N new)."""
    standoff: float = param(0.07, unit="m", range=(0.01, 0.2))
    """The align phase brings the gripper this far in front of its final pose, on the socket's axis [m]."""
    align_tolerance_px: float = param(1.5, unit="px", range=(0.1, 50.0))
    """Aligned when the tracking point is this close to its goal [px] (and the depth within 2 mm)..."""
    align_frames: int = param(8, unit="frames", range=(1, 300))
    """... in this many of its last readings and a quarter more, the newest among them (a reading that
    flickers out of a tolerance now and then restarts nothing)."""
    gain: float = param(1.5, unit="1/s", range=(0.001, 10.0))
    """IBVS gain lambda [1/s]."""
    angular_gain: float = param(1.5, unit="1/s", range=(0.0, 10.0))
    """Gain of the orientation alignment with the socket's axis [1/s]."""
    max_speed: float = param(0.03, unit="m/s", range=(0.001, 0.2))
    """Speed limit of the camera in the servo phases [m/s]."""
    stroke_speed: float = param(0.01, unit="m/s", range=(0.001, 0.1))
    """Speed of the final stroke along the socket's axis [m/s]."""
    approach_speed: float = param(0.02, unit="m/s", range=(0.0, 0.1), note="0: stroke_speed")
    """Speed of the stroke's first part, servoed on the camera, until ``slow_standoff`` [m/s]; 0:
    ``stroke_speed`` all the way. A faster approach closed too late to slow before the blades met the face."""
    slow_standoff: float = param(0.04, unit="m", range=(0.005, 0.2))
    """Where the stroke slows to ``stroke_speed``: this far before the final pose [m] (the blades meet the
    receptacle's face about 16 mm before it)."""
    press: float = param(0.16, unit="m", range=(0.0, 0.2))
    """Plug-in: the stroke's command goes this far past full insertion [m], in truth (the estimate's pace
    set by the approach ratio): the soft robot's tip lags its command by about this much to push the few
    newtons the receptacle's contacts take; with less, the blades stop where the contacts' hold ramps in."""
    press_speed: float = param(0.04, unit="m/s", range=(0.001, 0.1))
    """Plug-in: speed of the press, past the plan's full insertion [m/s] (its lateral correction scaled with
    it); the blades enter at ``stroke_speed``."""
    retreat: float = param(0.12, unit="m", range=(0.01, 0.2))
    """Distance backed off along the axis after the grip or release [m]: unplug pulls the plug out against
    the hold over it, and the soft robot's tip lags its command by about 10 cm to pull a few newtons."""
    retreat_speed: float = param(0.06, unit="m/s", range=(0.001, 0.1))
    """Speed of the retreat [m/s]."""
    settle: float = param(3.0, unit="s", range=(0.0, 30.0))
    """Time for the robot to reach its start pose before the task's clock starts [s]."""
    phase_timeout: float = param(30.0, unit="s", range=(0.5, 600.0))
    """Longest time in any one phase [s]."""
    lost_timeout: float = param(1.0, unit="s", range=(0.05, 60.0))
    """A detection missing this long ends the trial [s] (shorter gaps: the robot holds still)."""
    detector_model: str = ""
    """The ONNX socket/plug detector, with its ``model.json`` (classes, input size) beside it; '': the
    shipped one."""
    detector_threshold: float = param(0.4, unit="", range=(0.01, 0.99))
    """The YOLO score a detection needs."""
    detect_every: int = param(3, unit="frames", range=(1, 30))
    """YOLO runs on every this many camera frames (10 Hz at 30 fps); on the frames between, the tracker
    follows the target's own features inside its last box, moved with them (as when YOLO misses a frame)."""
    control_rate: float = param(100.0, unit="Hz", range=(1.0, 1000.0))
    """Rate of the velocity kinematics and the cable mapper [Hz]."""
    slider_max_rate: float = param(0.05, unit="m/s", range=(0.0001, 0.2))
    """Slider speed limit [m/s]."""
    meshcat_publish_period: float = param(1 / 15, unit="s", range=(0.001, 1.0))
    """Period of the Meshcat drawing in a recording [s]."""

    @property
    def model_path(self) -> Path:
        return Path(self.detector_model) if self.detector_model else DEFAULT_MODEL

    def X_WR(self, rng=None) -> RigidTransform:
        """The receptacle frame R in W (R's +z out of the wall, +y up), jittered when ``rng`` is given."""
        xyz, rpy = np.array(self.socket_xyz, float), np.zeros(3)
        if rng is not None:
            xyz = xyz + rng.uniform(-1, 1, 3) * self.socket_jitter
            rpy = np.radians(rng.uniform(-1, 1, 3) * self.socket_jitter_deg)
        facing = RotationMatrix(np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
        return RigidTransform(facing @ RotationMatrix(RollPitchYaw(rpy)), xyz)


def load_scenario(path: str | Path | None = None, text: str | None = None) -> PlugScenario:
    """The default scenario, updated from a YAML file and then from YAML text, then checked."""
    scenario = load_typed(PlugScenario, path, text)
    validate_scenario(scenario)
    return scenario


def validate_scenario(s: PlugScenario) -> None:
    """Raises ValueError naming the first field that makes no physical sense, with its allowed range."""
    check_rig(s)
    if s.approach_speed != 0 and not 1e-3 <= s.approach_speed <= 0.1:
        raise ValueError(
            f"approach_speed = {s.approach_speed}; allowed: 0 (the stroke_speed) or 0.001 to 0.1 m/s"
        )
    for name in ("socket_xyz", "socket_jitter"):
        if len(getattr(s, name)) != 3:
            raise ValueError(f"{name} = {getattr(s, name)}; allowed: 3 numbers [m]")
    for axis, value, (lo, hi) in zip(
        "xyz", s.socket_xyz, ((0.25, 0.6), (-0.2, 0.2), (0.3, 0.75)), strict=True
    ):
        if not lo <= value <= hi:
            raise ValueError(
                f"socket_xyz {axis} = {value}; allowed: {lo} to {hi} m (in front of the robot, in reach)"
            )
    if s.plant.mode != "tendon":
        raise ValueError(f"plant.mode = {s.plant.mode!r}; allowed: 'tendon' (the servo drives the sliders)")
    if s.camera.parent_frame != "camera":
        raise ValueError(f"camera.parent_frame = {s.camera.parent_frame!r}; allowed: 'camera' (eye-in-hand)")
    if not s.camera.depth:
        raise ValueError("camera.depth = false; allowed: true (the servo reads the depth image)")
    if s.detector_model and not (Path(s.detector_model).is_file() and s.detector_model.endswith(".onnx")):
        raise ValueError(f"detector_model = {s.detector_model!r}; allowed: an existing .onnx file, or ''")
