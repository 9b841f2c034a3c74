"""Checks of the settings that every experiment shares: each raises ValueError with one line naming the
field, its bad value and the allowed range, before any work starts."""

import dataclasses
import math
import os
from pathlib import Path

from ckm_drake.params import require_finite
from ckm_drake.plant import PlantParams
from systems.sim_camera import SimCameraConfig

PLANT_MODES = ("tendon", "kinematic")


def one_line(error: Exception) -> str:
    """An exception's message on one line (YAML and Drake errors span several)."""
    text = " ".join(str(error).split())
    return text or type(error).__name__


def check_fields(obj, prefix: str, *, positive=(), non_negative=(), choices=None, probabilities=()) -> None:
    """Every number of ``obj`` (a dataclass) finite; the named fields > 0, >= 0, in their choices, in
    [0, 1]."""
    require_finite(prefix.rstrip(".") or type(obj).__name__, dataclasses.asdict(obj))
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


def check_plant(p: PlantParams) -> None:
    check_fields(
        p,
        "plant.",
        positive=[
            "time_step",
            "spring_rate",
            "joint_damping",
            "cable_stiffness",
            "slider_mass",
            "slider_kp",
            "cross_mass",
        ],
        non_negative=["cable_damping", "pretension", "slider_kd", "payload_mass", "payload_offset"],
        choices={"mode": PLANT_MODES},
    )
    if p.time_step > 0.01:
        raise ValueError(f"plant.time_step = {p.time_step} s; allowed: (0, 0.01] (the SAP chain's stability)")


def check_camera(c: SimCameraConfig, prefix: str = "camera.") -> None:
    check_fields(c, prefix, positive=["fx", "fy", "fps", "near", "far"], non_negative=["noise_std"])
    for name, lo, hi in (("width", 16, 4096), ("height", 16, 4096)):
        value = getattr(c, name)
        if not lo <= value <= hi:
            raise ValueError(f"{prefix}{name} = {value}; allowed: {lo}-{hi} px")
    if not (0 <= c.cx <= c.width and 0 <= c.cy <= c.height):
        raise ValueError(f"{prefix}cx, cy = {c.cx}, {c.cy}; allowed: inside the {c.width} x {c.height} image")
    if not c.near < c.far:
        raise ValueError(f"{prefix}near = {c.near}, far = {c.far}; allowed: near < far")
    if c.fps > 240:
        raise ValueError(f"{prefix}fps = {c.fps}; allowed: (0, 240] Hz")
    for name in ("xyz", "rpy_deg"):
        if len(getattr(c, name)) != 3:
            raise ValueError(f"{prefix}{name} = {getattr(c, name)}; allowed: 3 numbers")
    if not 0 <= c.seed < 2**32:
        raise ValueError(f"{prefix}seed = {c.seed}; allowed: 0 to 2^32 - 1")


def check_station(s) -> None:
    """The backend and, for the hardware ones, the port and camera: named, existing, openable."""
    from diagrams.stations import Backend

    allowed = [b.value for b in Backend]
    if s.backend not in allowed:
        raise ValueError(f"station.backend = {s.backend!r}; allowed: {', '.join(map(repr, allowed))}")
    if s.backend == Backend.ROBOT:
        check_serial_port(s.port, "--port")
    if s.backend != Backend.SIMULATED:
        check_camera_source(s.camera, "--camera")


def check_serial_port(port: str, option: str) -> None:
    if not port:
        raise ValueError(f"{option}: missing; allowed: a serial device such as /dev/ttyACM0, or 'emulator'")
    path = Path(port)
    if not path.exists():
        raise ValueError(f"{option} {port}: no such device; allowed: an existing serial device or 'emulator'")
    if path.is_dir() or path.is_file():
        raise ValueError(f"{option} {port}: not a serial device; allowed: a tty such as /dev/ttyACM0")
    if not os.access(path, os.R_OK | os.W_OK):
        raise ValueError(f"{option} {port}: not readable and writable by this user")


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


def check_int_range(option: str, value: int, lo: int, hi: int) -> None:
    if not lo <= value <= hi:
        raise ValueError(f"{option} {value}; allowed: {lo}-{hi}")


def writable_dir(option: str, path: str | Path) -> Path:
    """Creates the folder (and its parents) or says why it cannot be written."""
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
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{option} {path}: is a folder; allowed: a file path")
    parent = p.parent if str(p.parent) else Path(".")
    writable_dir(f"{option} {path}: its folder", parent)
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ValueError(f"{option} {path}: not writable")
    return p
