"""An Intel RealSense D435i through the RealSense SDK (pyrealsense2, the 'realsense' extra): colour and depth
aligned to the colour (``rs.align``), the device's own intrinsics, distortion and depth scale.

The driver opens the device's sensors itself (the colour and the depth sensor, each with its stream
profile) and syncs their frames with the SDK's ``syncer``: the same code path for a camera on USB and for
the SDK's ``software_device``, into which the tests inject rendered frames with their intrinsics.
No pydrake here.
"""

import contextlib
import ctypes
import dataclasses
import time

import numpy as np

from hardware_interface.cameras import CameraError, _GrabberThread


def import_pyrealsense2():
    """The pyrealsense2 module. Its wheel links libusb-1.0; where the system has none, the one that the
    ``libusb-package`` wheel carries is loaded first."""
    try:
        import pyrealsense2 as rs

        return rs
    except ImportError as e:
        if "libusb" not in str(e):
            raise CameraError(
                "RealSense support needs pyrealsense2: pip install 'ckm-drake[realsense]'"
            ) from e
    try:
        import libusb_package

        ctypes.CDLL(str(libusb_package.get_library_path()), mode=ctypes.RTLD_GLOBAL)
        import pyrealsense2 as rs
    except (ImportError, OSError) as e:
        raise CameraError(
            "pyrealsense2 needs libusb-1.0: install the system's (Debian: libusb-1.0-0) or "
            "pip install libusb-package"
        ) from e
    return rs


@dataclasses.dataclass(frozen=True)
class Intrinsics:
    """A stream's pinhole intrinsics [px] as the device reports them, its distortion model and
    coefficients, and the depth unit [m]."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    model: str
    coeffs: tuple[float, ...]
    depth_scale: float


@dataclasses.dataclass(frozen=True)
class Mode:
    width: int
    height: int
    fps: int

    def __str__(self) -> str:
        return f"{self.width}x{self.height}@{self.fps}"


class ModeError(ValueError):
    """The device offers no colour and depth stream at the mode asked for; the text names those it offers."""


def _modes(sensor, rs, stream, fmt) -> dict[Mode, object]:
    out = {}
    for profile in sensor.get_stream_profiles():
        if profile.stream_type() == stream and profile.format() == fmt:
            video = profile.as_video_stream_profile()
            out[Mode(video.width(), video.height(), profile.fps())] = profile
    return out


class RealSenseCamera(_GrabberThread):
    """Colour (RGB) and depth aligned to it [m], at ``width`` x ``height`` and ``fps`` (both streams), from
    the device with ``serial`` (default: the first), or from ``device`` (an ``rs.device``, such as a
    ``software_device``). ``intrinsics`` (the colour stream's: the aligned depth's too) and ``mode`` are
    read at ``start()``; a mode the device does not offer raises :class:`ModeError`."""

    has_depth = True

    def __init__(
        self, *, width: int = 640, height: int = 480, fps: int = 30, serial: str | None = None, device=None
    ):
        super().__init__("realsense")
        self.mode = Mode(int(width), int(height), int(fps))
        self._serial, self._device = serial, device
        self._sensors: list = []
        self._syncer = self._align = None
        self.intrinsics: Intrinsics | None = None

    def start(self) -> "RealSenseCamera":
        rs = import_pyrealsense2()
        device = self._device if self._device is not None else self._find(rs)
        colour = depth = None
        for sensor in device.query_sensors():
            if _modes(sensor, rs, rs.stream.color, rs.format.rgb8):
                colour = sensor
            elif _modes(sensor, rs, rs.stream.depth, rs.format.z16):
                depth = sensor
        if colour is None or depth is None:
            raise CameraError("the RealSense device has no RGB colour and z16 depth streams")
        colour_modes = _modes(colour, rs, rs.stream.color, rs.format.rgb8)
        depth_modes = _modes(depth, rs, rs.stream.depth, rs.format.z16)
        if self.mode not in colour_modes or self.mode not in depth_modes:
            both = sorted(set(colour_modes) & set(depth_modes), key=lambda m: (m.width, m.height, m.fps))
            raise ModeError(
                f"camera mode {self.mode} (camera.width x camera.height @ camera.fps); the RealSense offers "
                f"colour and depth at {', '.join(map(str, both)) or 'no common mode'}"
            )
        profiles = {colour: colour_modes[self.mode], depth: depth_modes[self.mode]}
        self._syncer, self._align = rs.syncer(), rs.align(rs.stream.color)
        try:
            for sensor, profile in profiles.items():
                sensor.open(profile)
                self._sensors.append(sensor)
            for sensor in self._sensors:
                sensor.start(self._syncer)
        except RuntimeError as e:
            self._close()
            raise CameraError(f"cannot start the RealSense camera: {e}") from e
        video = profiles[colour].as_video_stream_profile().get_intrinsics()
        model = str(video.model).split(".")[-1]
        self.intrinsics = Intrinsics(
            video.width, video.height, video.fx, video.fy, video.ppx, video.ppy, model,
            tuple(float(c) for c in video.coeffs), float(depth.as_depth_sensor().get_depth_scale()),
        )  # fmt: skip
        self._start_thread()
        return self

    def _find(self, rs):
        devices = list(rs.context().query_devices())
        if self._serial:
            devices = [d for d in devices if d.get_info(rs.camera_info.serial_number) == self._serial]
        if not devices:
            which = f" with serial {self._serial}" if self._serial else ""
            raise CameraError(
                f"no RealSense camera{which} found: is it on a USB 3 port, and may this user open it "
                "(udev rules: 99-realsense-libusb.rules)?"
            )
        return devices[0]

    def _read(self):
        deadline = time.monotonic() + 1.0
        while True:  # a set with one stream's frame only (the other's came later) is waited past
            try:
                frames = self._syncer.wait_for_frames(1000)
            except RuntimeError:  # nothing in a second: a dropped stream or a pulled cable
                return None
            if frames.size() >= 2:
                break
            if time.monotonic() > deadline or self._stop.is_set():
                return None
        frames = self._align.process(frames)
        colour, depth = frames.get_color_frame(), frames.get_depth_frame()
        if not colour or not depth:
            return None
        rgb = np.asanyarray(colour.get_data()).copy()
        z = np.asanyarray(depth.get_data()).astype(np.float32) * np.float32(self.intrinsics.depth_scale)
        return rgb, z

    def _close(self) -> None:
        for sensor in self._sensors:
            for step in (sensor.stop, sensor.close):
                with contextlib.suppress(RuntimeError):  # not started, or the device is gone
                    step()
        self._sensors = []
