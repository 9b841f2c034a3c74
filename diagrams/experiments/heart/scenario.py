"""Every setting of the heart-tracking experiment, loaded from YAML and checked before any work starts."""

import dataclasses
from pathlib import Path

from ckm_drake.declared import param
from ckm_drake.params import RobotParams
from ckm_drake.plant import PlantParams
from diagrams.checks import check_range, check_rig
from diagrams.scenario_yaml import load_typed
from diagrams.stations import StationConfig
from systems.sim_camera import SimCameraConfig

SCENARIOS = Path(__file__).parents[2] / "scenarios"


def _default_camera() -> SimCameraConfig:
    return SimCameraConfig(noise_std=3.0, parent_frame="world", rpy_deg=[180.0, 0.0, 0.0])


@dataclasses.dataclass
class HeartScenario:
    """Every setting of a heart-tracking experiment (load from YAML with :func:`load_scenario`)."""

    station: StationConfig = dataclasses.field(default_factory=StationConfig)
    robot: RobotParams = dataclasses.field(default_factory=RobotParams)
    plant: PlantParams = dataclasses.field(default_factory=PlantParams)
    camera: SimCameraConfig = dataclasses.field(default_factory=_default_camera)
    laser_to_screen: float = param(0.15, unit="m", range=(0.01, 1.0))
    """Distance from the laser (straight robot) up to the screen [m]."""
    camera_to_screen: float = param(0.23, unit="m", range=(0.05, 2.0))
    """Distance from the camera down to the screen [m] (paper: 0.23 m)."""
    heart_duration: float = param(12.0, unit="s", range=(0.1, 600.0))
    """Time for the whole heart, the same for every point count [s]."""
    approach_time: float = param(2.0, unit="s", range=(0.0, 60.0))
    """Time at the first point before the heart starts; not counted in the metrics [s]."""
    first_points: int = param(0, unit="", range=(0, 322), note="0: all")
    """Track only the first N points (0: all), at the whole heart's pace (heart_duration / the point
    count per point); for short test runs."""
    gain: float = param(4.0, unit="1/s", note="0.001 to servo_rate: a faster loop rings")
    """Servo gain lambda [1/s]."""
    controller: str = param("planar_map", choices=("planar_map", "laser_ray"))
    """'planar_map': the paper's eq. 31 map to a tip velocity, laser direction held; 'laser_ray': the exact
    kinematics of the dot (where the tip's beam meets the screen) as the task, the redundancy pulled
    towards the straight pose."""
    posture_gain: float = param(1.0, unit="1/s", note="0 to control_rate")
    """Null-space pull towards the straight pose with the 'laser_ray' controller [1/s]."""
    reference: str = param("path", choices=("path", "points"))
    """'path': follow the polyline through the points with feed-forward; 'points': step to each point."""
    servo_rate: float = param(30.0, unit="Hz", note="1 Hz to 1 / plant.time_step")
    """Rate of the eye-to-hand servo [Hz]."""
    control_rate: float = param(100.0, unit="Hz", note="1 Hz to 1 / plant.time_step")
    """Rate of the velocity kinematics and the cable mapper [Hz]."""
    slider_max_rate: float = param(0.05, unit="m/s", range=(0.0001, 0.2))
    """Slider speed limit [m/s]."""
    calibration_offsets: list[float] = param(
        factory=lambda: [-0.012, 0.0, 0.012], unit="m", range=(-0.05, 0.05)
    )
    """Tip offsets along x and y of the calibration grid [m]."""
    calibration_settle: float = param(1.0, unit="s", range=(0.05, 10.0))
    """Settling time at each calibration pose [s]."""
    render_margin: float = param(16.0, unit="px", range=(0.0, 1000.0), note="0: whole frames")
    """The camera renders only what it can see: each frame only the heart's bounding box grown by this
    much [px] (the whole frame whenever the dot is outside it: nothing else on the screen moves), and
    not the robot where the screen hides it from the camera (``scene.screen_hides_below``). 0: whole
    frames of the whole scene. The images are the same either way (tested; the windowed camera also
    checks itself against a whole frame once a second)."""
    meshcat_publish_period: float = param(1 / 15, unit="s", range=(0.001, 1.0))
    """Period of the Meshcat drawing in a recording [s]."""


def load_scenario(path: str | Path | None = None, text: str | None = None) -> HeartScenario:
    """The default scenario, updated from a YAML file and then from YAML text (either may be None), then
    checked (:func:`validate_scenario`). Raises ValueError with one line naming what is wrong."""
    scenario = load_typed(HeartScenario, path, text)
    validate_scenario(scenario)
    return scenario


def validate_scenario(s: HeartScenario) -> None:
    """Raises ValueError naming the first field that makes no physical sense, with its allowed range."""
    check_rig(s)
    for name in ("control_rate", "servo_rate"):
        rate = getattr(s, name)
        if not 1.0 <= rate <= 1.0 / s.plant.time_step:
            raise ValueError(
                f"{name} = {rate} Hz; allowed: 1 Hz up to 1 / plant.time_step "
                f"= {1.0 / s.plant.time_step:g} Hz"
            )
    check_range("gain", s.gain, 1e-3, s.servo_rate, "1/s (up to servo_rate: a faster loop rings)")
    check_range("posture_gain", s.posture_gain, 0.0, s.control_rate, "1/s (up to control_rate)")
    if not 2 <= len(set(s.calibration_offsets)) == len(s.calibration_offsets) <= 7:
        raise ValueError(
            f"calibration_offsets = {s.calibration_offsets}; allowed: 2 to 7 different offsets [m]"
        )
    if s.plant.time_step >= s.heart_duration:
        raise ValueError(
            f"heart_duration = {s.heart_duration} s; allowed: longer than plant.time_step "
            f"= {s.plant.time_step} s"
        )
    if s.plant.mode != "tendon":
        raise ValueError(f"plant.mode = {s.plant.mode!r}; allowed: 'tendon' (the servo drives the sliders)")
    if s.camera_to_screen <= s.camera.near:
        raise ValueError(
            f"camera_to_screen = {s.camera_to_screen} m; allowed: beyond camera.near = {s.camera.near} m"
        )
