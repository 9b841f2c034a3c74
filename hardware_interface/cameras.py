"""Camera drivers that grab on their own thread and hand out the latest frame with its timestamp.

No pydrake here: the Drake side (``systems/camera_source.py``) polls ``latest()``. Timestamps are
``time.monotonic()`` seconds at the moment a frame was read; a recording (``LogCamera``) is played on the
diagram's clock instead (``frame_at(t)``).
"""

import atexit
import bisect
import dataclasses
import threading
import time

import cv2
import numpy as np


class CameraError(RuntimeError):
    """A camera that cannot be opened or read."""


@dataclasses.dataclass(frozen=True)
class Frame:
    rgb: np.ndarray  # (H, W, 3) uint8
    stamp: float  # time.monotonic() when read [s]; a clocked driver's: the diagram's time it was taken
    sequence: int
    depth: np.ndarray | None = None  # (H, W) float32 [m], where the camera has one


class _GrabberThread:
    """The shared part: a thread calling ``_read()`` and keeping the newest frame."""

    def __init__(self, name: str):
        self._name = name
        self._lock = threading.Lock()
        self._latest: Frame | None = None
        self._status = "stopped"
        self._dropped = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    @property
    def status(self) -> str:
        """'ok', 'dropped' (the last read failed; retrying), 'ended' (a file ran out) or 'stopped'."""
        return self._status

    @property
    def dropped_frames(self) -> int:
        return self._dropped

    def latest(self) -> Frame | None:
        with self._lock:
            return self._latest

    def _run(self) -> None:
        sequence = 0
        while not self._stop.is_set():
            try:
                result = self._read()
            except CameraError:
                result = None
            if result is None:
                if self._status == "ended":
                    return
                self._dropped += 1
                self._status = "dropped"
                time.sleep(0.01)
                continue
            rgb, depth = result
            sequence += 1
            with self._lock:
                self._latest = Frame(rgb, time.monotonic(), sequence, depth)
            self._status = "ok"

    def _start_thread(self) -> None:
        self._stop.clear()
        self._status = "ok"
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()
        # A daemon thread still inside the driver's C++ when the interpreter exits aborts the process
        # ("exception not rethrown") or hangs it; a camera left running is stopped before that.
        atexit.register(self.stop)

    def stop(self) -> None:
        atexit.unregister(self.stop)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._close()
        self._status = "stopped"

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class OpenCvCamera(_GrabberThread):
    """A camera, video file or stream URL through cv2.VideoCapture.

    A file is played at its own frame rate (as a live camera would deliver it) and its status becomes
    'ended' at its end. A device that cannot be opened raises CameraError at ``start()``.
    """

    def __init__(self, source: int | str, *, width: int | None = None, height: int | None = None):
        super().__init__(f"camera-{source}")
        self.source = source
        self._size = (width, height)
        self._capture = None
        self._period = 0.0
        self._is_file = isinstance(source, str) and "://" not in source
        self._next = 0.0

    def start(self) -> "OpenCvCamera":
        cap = cv2.VideoCapture(self.source)
        if not cap.isOpened():
            raise CameraError(f"cannot open camera source {self.source!r} (no such device, file or stream)")
        w, h = self._size
        if w and h:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, w)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
        fps = cap.get(cv2.CAP_PROP_FPS)
        self._period = 1.0 / fps if self._is_file and fps and fps > 0 else 0.0
        self._capture = cap
        self._next = time.monotonic()
        self._start_thread()
        return self

    def _read(self):
        if self._period:
            delay = self._next - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self._next += self._period
        ok, bgr = self._capture.read()
        if not ok:
            if self._is_file:
                self._status = "ended"
            return None
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), None

    def _close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None


class LogCamera:
    """A flight log's camera (``ckm_drake/flight_log``) played on the diagram's clock: ``frame_at(t)`` is
    the newest colour frame (with its depth) that the logged run took at or before its time t, stamped with
    the time it was taken, so that a frame taken 3.0 s into the logged run arrives 3.0 s into this one
    however fast this machine runs the diagram (on the wall clock a slower diagram would see the logged
    robot run ahead of its own). Frames are decoded when first asked for. ``K``: its calibration's intrinsic
    matrix. ``status``: 'ok', then 'ended' once its last frame is older than a frame period."""

    clocked = True
    dropped_frames = 0

    def __init__(self, path):
        self.path = path
        self.has_depth = False
        self.K = None
        self.size: tuple[int, int] | None = None
        """(width, height) of its calibration [px]."""
        self._frames: list = []
        self._stamps: list[float] = []
        self._decoded: Frame | None = None
        self._status = "stopped"
        self._period = 0.0

    @property
    def status(self) -> str:
        return self._status

    def start(self) -> "LogCamera":
        from ckm_drake import flight_log
        from ckm_drake.flight_log.reader import FlightLog, LogError

        try:
            log = FlightLog(self.path)
            self._frames = [f for f in log.frames() if f.colour is not None]
        except LogError as e:
            raise CameraError(str(e)) from e
        if not self._frames:
            raise CameraError(f"{self.path}: no camera frames ({flight_log.COLOUR}) in it")
        self._stamps = [f.image_time for f in self._frames]
        self._period = float(np.median(np.diff(self._stamps))) if len(self._stamps) > 1 else 0.0
        self.has_depth = any(f.depth is not None for f in self._frames)
        calibration = log.messages(flight_log.CALIBRATION)
        self.K = np.array(calibration[0].K).reshape(3, 3) if calibration else None
        self.size = (calibration[0].width, calibration[0].height) if calibration else None
        self._status = "ok"
        # decoded once now, before the robot is enabled: the first also draws a simulated camera's noise
        # bank (a few tenths of a second, longer than the Teensy's watchdog lets the diagram stall)
        self.frame_at(self._stamps[0])
        return self

    def frame_at(self, t: float) -> Frame | None:
        """The newest frame taken at or before ``t`` [s]; CameraError if it does not give the pixels the
        logged run saw."""
        from ckm_drake.flight_log.reader import LogError

        k = bisect.bisect_right(self._stamps, t + 1e-9) - 1
        if self._stamps and t > self._stamps[-1] + self._period:
            self._status = "ended"
        if k < 0:
            return None
        if self._decoded is None or self._decoded.sequence != k + 1:
            try:
                rgb, z = self._frames[k].load()
            except LogError as e:
                raise CameraError(str(e)) from e
            self._decoded = Frame(rgb, self._stamps[k], k + 1, z)
        return self._decoded

    def stop(self) -> None:
        self._frames, self._decoded = [], None
        self._status = "stopped"

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
