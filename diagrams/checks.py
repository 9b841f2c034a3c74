"""Checks of the settings that every experiment shares: each raises ValueError with one line naming the
field, its bad value and the allowed range, before any work starts."""

import dataclasses
import math
import os
from pathlib import Path

from ckm_drake.params import require_finite, validate_robot_params
from ckm_drake.plant import PlantParams
from systems.sim_camera import SimCameraConfig

PLANT_MODES = ("tendon", "kinematic")


def one_line(error: Exception) -> str:
    """An exception's message on one line (YAML and Drake errors span several)."""
    text = " ".join(str(error).split())
    return text or type(error).__name__


def check_fields(
    obj, prefix: str, *, positive=(), non_negative=(), ranges=None, choices=None, probabilities=()
) -> None:
    """Every number of ``obj`` (a dataclass) finite; the named fields > 0, >= 0, within their (lo, hi,
    unit) range, in their choices, in [0, 1]."""
    require_finite(prefix.rstrip(".") or type(obj).__name__, dataclasses.asdict(obj))
    for name, (lo, hi, unit) in (ranges or {}).items():
        check_range(f"{prefix}{name}", getattr(obj, name), lo, hi, unit)
    for name in positive:
        value = getattr(obj, name)
        if not value > 0:
            raise ValueError(f"{prefix}{name} = {value}; allowed: a finite number > 0")
    for name in non_negative:
        value = getattr(obj, name)
        if not value >= 0:
            raise ValueError(f"{prefix}{name} = {value}; allowed: a finite number >= 0")
    for name in probabilities:
        value = getattr(obj, name)
        if not 0 <= value <= 1:
            raise ValueError(f"{prefix}{name} = {value}; allowed: a probability in [0, 1]")
    for name, allowed in (choices or {}).items():
        value = getattr(obj, name)
        if value not in allowed:
            raise ValueError(f"{prefix}{name} = {value!r}; allowed: {', '.join(map(repr, allowed))}")


def check_range(name: str, value, lo: float, hi: float, unit: str = "") -> None:
    """``lo <= value <= hi``, else ValueError naming ``name``, the value and the range [``unit``]."""
    if not lo <= value <= hi:
        raise ValueError(f"{name} = {value}; allowed: {lo:g} to {hi:g}{' ' + unit if unit else ''}")


PLANT_RANGES = {  # what a tabletop cable-driven robot can physically have (and the SAP solver can step)
    "time_step": (1e-4, 0.01, "s"),
    "spring_rate": (10.0, 1e6, "N/m"),
    "joint_damping": (1e-4, 100.0, "N m s/rad"),
    "cable_stiffness": (100.0, 1e7, "N/m"),
    "cable_damping": (0.0, 1e5, "N s/m"),
    "pretension": (0.0, 500.0, "N"),
    "slider_mass": (1e-3, 10.0, "kg"),
    "slider_kp": (1.0, 1e8, "N/m"),
    "slider_kd": (0.0, 1e6, "N s/m"),
    "cross_mass": (1e-4, 1.0, "kg"),
    "payload_mass": (0.0, 2.0, "kg"),
    "payload_offset": (0.0, 0.2, "m"),
}


def check_plant(p: PlantParams) -> None:
    check_fields(p, "plant.", ranges=PLANT_RANGES, choices={"mode": PLANT_MODES})


def check_camera(c: SimCameraConfig, prefix: str = "camera.") -> None:
    ranges = {
        "width": (16, 1920, "px"),
        "height": (16, 1200, "px"),
        "fx": (10.0, 1e4, "px"),
        "fy": (10.0, 1e4, "px"),
        "fps": (1.0, 240.0, "Hz"),
        "noise_std": (0.0, 100.0, "levels"),
        "near": (1e-3, 1.0, "m"),
        "far": (0.01, 100.0, "m"),
        "depth_min_range": (0.0, 1.0, "m"),
        "depth_max_range": (0.1, 20.0, "m"),
        "depth_fx": (0.0, 1e4, "px (0: fx)"),
    }
    check_fields(c, prefix, ranges=ranges)
    if not c.depth_min_range < c.depth_max_range:
        raise ValueError(
            f"{prefix}depth_min_range = {c.depth_min_range}, depth_max_range = {c.depth_max_range}; "
            "allowed: depth_min_range < depth_max_range"
        )
    if not (0 <= c.cx <= c.width and 0 <= c.cy <= c.height):
        raise ValueError(f"{prefix}cx, cy = {c.cx}, {c.cy}; allowed: inside the {c.width} x {c.height} image")
    if not c.near < c.far:
        raise ValueError(f"{prefix}near = {c.near}, far = {c.far}; allowed: near < far")
    for name in ("xyz", "rpy_deg"):
        if len(getattr(c, name)) != 3:
            raise ValueError(f"{prefix}{name} = {getattr(c, name)}; allowed: 3 numbers")
    if c.render_window:
        w = c.render_window
        if len(w) != 4 or not (0 <= w[0] < c.cx < w[2] <= c.width and 0 <= w[1] < c.cy < w[3] <= c.height):
            raise ValueError(
                f"{prefix}render_window = {w}; allowed: [] or [x0, y0, x1, y1] px inside the "
                f"{c.width} x {c.height} image, around the principal point ({c.cx}, {c.cy})"
            )
    if not 0 <= c.seed < 2**32:
        raise ValueError(f"{prefix}seed = {c.seed}; allowed: 0 to 2^32 - 1")


def check_rig(s) -> None:
    """What every experiment's scenario holds: its ``station``, ``robot``, ``plant`` and ``camera``."""
    check_station(s.station)
    validate_robot_params(s.robot)
    check_plant(s.plant)
    check_camera(s.camera)


def check_station(s) -> None:
    """The backend and, for the hardware ones, the port and camera: named, existing, openable."""
    from diagrams.stations import Backend

    allowed = [b.value for b in Backend]
    if s.backend not in allowed:
        raise ValueError(f"station.backend = {s.backend!r}; allowed: {', '.join(map(repr, allowed))}")
    if s.emulator not in ("python", "firmware"):
        raise ValueError(f"station.emulator = {s.emulator!r}; allowed: 'python', 'firmware'")
    if s.backend == Backend.ROBOT:
        check_serial_port(s.port, "--port")
    if s.backend != Backend.SIMULATED:
        check_camera_source(s.camera, "--camera")


def check_serial_port(port: str, option: str) -> None:
    """An existing tty this user may open (opened and closed at once, without becoming its controller)."""
    if not port:
        raise ValueError(f"{option}: missing; allowed: a serial device such as /dev/ttyACM0, or 'emulator'")
    path = Path(port)
    if not path.exists():
        raise ValueError(f"{option} {port}: no such device; allowed: an existing serial device or 'emulator'")
    if path.is_dir() or path.is_file():
        raise ValueError(f"{option} {port}: not a serial device; allowed: a tty such as /dev/ttyACM0")
    if not os.access(path, os.R_OK | os.W_OK):
        raise ValueError(f"{option} {port}: not readable and writable by this user")
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError as e:
        raise ValueError(f"{option} {port}: cannot be opened ({e.strerror})") from e
    try:
        if not os.isatty(fd):
            raise ValueError(f"{option} {port}: not a serial device; allowed: a tty such as /dev/ttyACM0")
    finally:
        os.close(fd)


def check_camera_source(source: str, option: str) -> None:
    if not source:
        raise ValueError(
            f"{option}: missing; allowed: a device index, a video file, a stream URL or 'realsense'"
        )
    if source == "realsense" or "://" in source:
        return
    if source.isdigit():
        if not 0 <= int(source) < 64:
            raise ValueError(f"{option} {source}: allowed device indices 0-63")
        return
    path = Path(source)
    if not path.is_file():
        raise ValueError(
            f"{option} {source}: no such file; allowed: a device index, a video file, a stream URL "
            "or 'realsense'"
        )


def check_positive(option: str, value: float, unit: str = "") -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{option} {value}; allowed: a finite number > 0{' ' + unit if unit else ''}")


def existing_file(option: str, path: str | Path) -> Path:
    """An input file that exists and is a regular file."""
    p = Path(path)
    if not str(path):
        raise ValueError(f"{option} '': allowed: a file path")
    if p.is_dir():
        raise ValueError(f"{option} {path}: is a folder; allowed: a YAML file")
    if not p.exists():
        raise ValueError(f"{option} {path}: no such file")
    if not p.is_file():
        raise ValueError(f"{option} {path}: not a regular file; allowed: a YAML file")
    return p


def writable_dir(option: str, path: str | Path) -> Path:
    """Creates the folder (and its parents) or says why it cannot be written."""
    if not str(path):
        raise ValueError(f"{option} '': allowed: a folder path")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{option} {path}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{option} {path}: cannot create the folder ({e.strerror})") from e
    if not os.access(p, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: the folder is not writable")
    return p


def writable_file(option: str, path: str | Path) -> Path:
    """A file path that is not a folder and whose folder exists (created if need be) and can be written;
    the file itself is neither created nor truncated."""
    if not str(path):
        raise ValueError(f"{option} '': allowed: a file path")
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{option} {path}: is a folder; allowed: a file path")
    parent = p.parent if str(p.parent) else Path(".")
    writable_dir(f"{option} {path}: its folder", parent)
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ValueError(f"{option} {path}: not writable")
    return p
