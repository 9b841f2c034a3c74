"""Checks of the settings that every experiment shares: each raises ValueError with one line naming the
field, its bad value and the allowed range, before any work starts."""

import os
import tempfile
from pathlib import Path

from ckm_drake import declared
from ckm_drake.params import validate_robot_params
from systems.sim_camera import SimCameraConfig


def one_line(error: Exception) -> str:
    """An exception's message on one line (YAML and Drake errors span several)."""
    text = " ".join(str(error).split())
    return text or type(error).__name__


def check_range(name: str, value, lo: float, hi: float, unit: str = "") -> None:
    """``lo <= value <= hi``, else ValueError naming ``name``, the value and the range [``unit``]."""
    if not lo <= value <= hi:
        raise ValueError(f"{name} = {value}; allowed: {lo:g} to {hi:g}{' ' + unit if unit else ''}")


def check_camera(c: SimCameraConfig, prefix: str = "camera.") -> None:
    """What the camera's declared ranges cannot say alone."""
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


def check_rig(s) -> None:
    """A scenario with a ``station``, ``robot``, ``plant`` and ``camera``: every declared field in its range
    (``ckm_drake.declared``), then what the ranges cannot say alone."""
    from ckm_drake.plant import simulated_robot

    declared.check(s)  # first: its errors name the scenario's fields (robot.physical.spring_rate)
    validate_robot_params(s.robot)
    simulated_robot(s.robot, s.plant)  # its file readable and valid
    check_station(s.station)
    check_camera(s.camera)


def check_station(s) -> None:
    """The backend and, for the hardware ones, the port and camera: named, existing, openable."""
    from diagrams.stations import Backend

    if s.backend == Backend.ROBOT:
        check_serial_port(s.port, "--port")
    if s.backend != Backend.SIMULATED:
        check_camera_source(s.camera, "--camera")


def check_teensy_port(port: str, option: str = "--port") -> None:
    """A serial device this user may open, or 'emulator' (a dry run spawns one)."""
    if port != "emulator":
        check_serial_port(port, option)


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
            f"{option}: missing; allowed: a device index, a video file, a stream URL, a flight log (.mcap) "
            "or 'realsense'"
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
            f"{option} {source}: no such file; allowed: a device index, a video file, a stream URL, "
            "a flight log (.mcap) or 'realsense'"
        )
    if path.suffix == ".mcap":
        from ckm_drake.flight_log import COLOUR
        from ckm_drake.flight_log.reader import FlightLog

        log = FlightLog(path)  # LogError (a ValueError): one line
        if not log.count(COLOUR):
            raise ValueError(f"{option} {source}: a flight log without camera frames ({COLOUR})")
        return
    import cv2

    capture = cv2.VideoCapture(str(path))
    try:
        if not (capture.isOpened() and capture.read()[0]):
            raise ValueError(f"{option} {source}: not a video OpenCV can read (no frame in it)")
    finally:
        capture.release()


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
        raise ValueError(f"{option} {path}: is a folder; allowed: a regular file's path")
    if (p.exists() or p.is_symlink()) and not p.is_file():
        raise ValueError(
            f"{option} {path}: not a regular file (a device, pipe or socket); allowed: a file path"
        )
    parent = p.parent if str(p.parent) else Path(".")
    writable_dir(f"{option} {path}: its folder", parent)
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ValueError(f"{option} {path}: not writable")
    try:  # what access() cannot tell (a virtual file system such as /proc): a file made and removed
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".ckm-probe-"):
            pass
    except OSError as e:
        raise ValueError(f"{option} {path}: its folder takes no new file ({e.strerror})") from None
    return p
