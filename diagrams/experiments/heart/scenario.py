"""Every setting of the heart-tracking experiment, loaded from YAML and checked before any work starts."""

import dataclasses
from pathlib import Path

from ckm_drake.params import RobotParams
from ckm_drake.plant import PlantParams
from diagrams.checks import check_fields, check_range, check_rig
from diagrams.scenario_yaml import load_typed
from diagrams.stations import StationConfig
from systems.sim_camera import SimCameraConfig

SCENARIOS = Path(__file__).parents[2] / "scenarios"
CONTROLLERS = ("planar_map", "laser_ray")
REFERENCES = ("path", "points")


def _default_camera() -> SimCameraConfig:
    return SimCameraConfig(noise_std=3.0, parent_frame="world", rpy_deg=[180.0, 0.0, 0.0])


@dataclasses.dataclass
class HeartScenario:
    """Every setting of a heart-tracking experiment (load from YAML with :func:`load_scenario`)."""

    station: StationConfig = dataclasses.field(default_factory=StationConfig)
    robot: RobotParams = dataclasses.field(default_factory=RobotParams)
    plant: PlantParams = dataclasses.field(default_factory=PlantParams)
    camera: SimCameraConfig = dataclasses.field(default_factory=_default_camera)
    laser_to_screen: float = 0.15
    """Distance from the laser (straight robot) up to the screen [m]."""
    camera_to_screen: float = 0.23
    """Distance from the camera down to the screen [m] (paper: 0.23 m)."""
    heart_duration: float = 12.0
    """Time for the whole heart, the same for every point count [s]."""
    approach_time: float = 2.0
    """Time at the first point before the heart starts; not counted in the metrics [s]."""
    first_points: int = 0
    """Track only the first N points (0: all), at the whole heart's pace (heart_duration / the point
    count per point); for short test runs."""
    gain: float = 4.0
    """Servo gain lambda [1/s]."""
    controller: str = "planar_map"
    """'planar_map': the paper's eq. 31 map to a tip velocity, laser direction held; 'laser_ray': the exact
    kinematics of the dot (where the tip's beam meets the screen) as the task, the redundancy pulled
    towards the straight pose."""
    posture_gain: float = 1.0
    """Null-space pull towards the straight pose with the 'laser_ray' controller [1/s]."""
    reference: str = "path"
    """'path': follow the polyline through the points with feed-forward; 'points': step to each point."""
    servo_rate: float = 30.0
    """Rate of the eye-to-hand servo [Hz]."""
    control_rate: float = 100.0
    """Rate of the velocity kinematics and the cable mapper [Hz]."""
    slider_max_rate: float = 0.05
    """Slider speed limit [m/s]."""
    calibration_offsets: list[float] = dataclasses.field(default_factory=lambda: [-0.012, 0.0, 0.012])
    """Tip offsets along x and y of the calibration grid [m]."""
    calibration_settle: float = 1.0
    """Settling time at each calibration pose [s]."""
    render_margin: float = 16.0
    """The camera renders only what it can see: each frame only the heart's bounding box grown by this
    much [px] (the whole frame whenever the dot is outside it: nothing else on the screen moves), and
    not the robot where the screen hides it from the camera (``scene.screen_hides_below``). 0: whole
    frames of the whole scene. The images are the same either way (tested; the windowed camera also
    checks itself against a whole frame once a second)."""
    meshcat_publish_period: float = 1 / 15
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
    check_fields(
        s,
        "",
        positive=["servo_rate", "control_rate"],
        ranges={
            "laser_to_screen": (0.01, 1.0, "m"),
            "camera_to_screen": (0.05, 2.0, "m"),
            "heart_duration": (0.1, 600.0, "s"),
            "approach_time": (0.0, 60.0, "s"),
            "first_points": (0, 322, "(0: all)"),
            "slider_max_rate": (1e-4, 0.2, "m/s"),
            "calibration_settle": (0.05, 10.0, "s"),
            "meshcat_publish_period": (1e-3, 1.0, "s"),
            "render_margin": (0.0, 1000.0, "px (0: whole frames)"),
        },
        choices={"controller": CONTROLLERS, "reference": REFERENCES},
    )
    check_range("gain", s.gain, 1e-3, s.servo_rate, "1/s (up to servo_rate: a faster loop rings)")
    check_range("posture_gain", s.posture_gain, 0.0, s.control_rate, "1/s (up to control_rate)")
    if not 2 <= len(set(s.calibration_offsets)) == len(s.calibration_offsets) <= 7:
        raise ValueError(
            f"calibration_offsets = {s.calibration_offsets}; allowed: 2 to 7 different offsets [m]"
        )
    if max(abs(v) for v in s.calibration_offsets) > 0.05:
        raise ValueError(f"calibration_offsets = {s.calibration_offsets}; allowed: within +/-0.05 m")
    for name in ("control_rate", "servo_rate"):
        rate = getattr(s, name)
        if not 1.0 <= rate <= 1.0 / s.plant.time_step:
            raise ValueError(
                f"{name} = {rate} Hz; allowed: 1 Hz up to 1 / plant.time_step "
                f"= {1.0 / s.plant.time_step:g} Hz"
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
