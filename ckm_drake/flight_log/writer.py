"""Writes a flight log: MCAP through Foxglove's SDK, with Foxglove's own schemas for images, calibration,
annotations and transforms (so the file opens in Foxglove with no plug-in) and JSON for the rest.

Everything is handed to one worker thread, in batches, which encodes the images (PNG, or JPEG colour)
and writes, so that the simulation does not wait on it; the file is flushed about every ``flush_period``
[s] of wall time, which closes the chunk being written: a process killed outright loses at most that
much. At most ``max_images`` images wait at a time: a simulated run that makes them faster than they
are encoded waits for the encoder rather than filling the memory; a run on the wall clock
(``wait_for_images=False``) drops the camera frame instead and counts it, so that logging never holds up a
robot's set-point stream.
"""

import collections
import contextlib
import json
import math
import os
import threading
import time
from pathlib import Path

import cv2
import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove import messages as fm
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from ckm_drake.flight_log import COLOUR, DEPTH, png

COLOUR_FORMATS = ("png", "jpeg")
NICENESS = 19
"""The writer thread's: it takes the cores the renderer and the detector leave idle."""


def nanoseconds(t: float) -> int:
    return int(round(t * 1e9))


def _stamp(t: float) -> fm.Timestamp:
    ns = max(nanoseconds(t), 0)
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def millimetres(depth_m: np.ndarray) -> np.ndarray:
    """A depth image [m] as 16-bit millimetres, rounded; 0 where there is none (NaN, inf, past 65.535 m)."""
    mm = np.asarray(depth_m, np.float32) * np.float32(1000.0)
    mm[~(mm < 65535.5)] = 0.0
    np.maximum(mm, 0.0, out=mm)
    return (mm + np.float32(0.5)).astype(np.uint16)


def plain(value):
    """``value`` as JSON data: arrays as lists; NaN as null and infinities as the strings 'inf' and '-inf'
    (JSON has neither; ``reader.restore`` turns them back)."""
    if type(value) is float and math.isfinite(value):  # the common case first
        return value
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [plain(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        value = float(value)
        if math.isnan(value):
            return None
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return value
    return value


class FlightLogWriter:
    """One MCAP file. Log calls return at once; ``close()`` (or the ``with`` block's end) writes the rest
    and the file's summary. An error on the worker thread is raised by the next call."""

    def __init__(
        self,
        path: str | Path,
        *,
        colour_format: str = "png",
        jpeg_quality: int = 90,
        flush_period: float = 1.0,
        max_images: int = 8,
        wait_for_images: bool = True,
    ):
        if colour_format not in COLOUR_FORMATS:
            raise ValueError(f"colour format {colour_format!r}; allowed: {', '.join(COLOUR_FORMATS)}")
        self.path = Path(path)
        self._colour_format = colour_format
        self._jpeg_quality = int(jpeg_quality)
        self._flush_period = flush_period
        self._context = foxglove.Context()
        # PNG and JPEG are compressed already: zstd over them costs time and saves little
        options = MCAPWriteOptions(compression=MCAPCompression.Lz4, chunk_size=1 << 20)
        self._writer = foxglove.open_mcap(
            str(self.path), allow_overwrite=True, context=self._context, writer_options=options
        )
        self._channels: dict[str, object] = {}
        self._pending: collections.deque = collections.deque()
        self._images = threading.BoundedSemaphore(max_images)
        self._wait_for_images = wait_for_images
        self.dropped_frames = 0
        """Camera frames not logged (``wait_for_images=False``): the encoder was ``max_images`` behind."""
        self._wake = threading.Event()
        self._error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._work, name=f"flight-log-{self.path.name}", daemon=True)
        self._thread.start()

    # --- what the run logs --------------------------------------------------------------------------------

    def attach(self, name: str, media_type: str, data: bytes | str) -> None:
        """A file stored with the log (the scenario, the robot's YAML)."""
        data = data.encode() if isinstance(data, str) else data
        self._put(("attach", name, media_type, data))

    def metadata(self, name: str, values: dict) -> None:
        """A named record of strings (non-strings are written as JSON)."""
        text = {k: v if isinstance(v, str) else json.dumps(plain(v)) for k, v in values.items()}
        self._put(("metadata", name, text))

    def json(self, topic: str, t: float, payload: dict) -> None:
        """A JSON message at ``t`` [s]; the payload gets ``t`` itself, exactly. The payload is read on the
        worker: it must not change after the call (arrays are copied now)."""
        payload = {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in payload.items()}
        self._put(("json", topic, t, payload))

    def frame(self, t: float, stamp: float, rgb: np.ndarray, depth_m, frame_id: str) -> bool:
        """One camera frame taken at ``stamp`` [s]: its colour (and depth [m], or None) on their topics
        (``flight_log.COLOUR``, ``flight_log.DEPTH``). Returns False where it was dropped, not logged."""
        images = 1 if depth_m is None else 2
        for k in range(images):
            if not self._images.acquire(blocking=self._wait_for_images):
                for _ in range(k):
                    self._images.release()
                self.dropped_frames += 1
                return False
        colour = np.array(rgb[:, :, :3], np.uint8)
        self._put(("image", COLOUR, t, stamp, colour, frame_id, self._colour_format), reserved=True)
        if depth_m is not None:
            self._put(
                ("image", DEPTH, t, stamp, np.array(depth_m, np.float32), frame_id, "png"), reserved=True
            )
        return True

    def calibration(self, topic: str, t: float, stamp: float, K, width: int, height: int, frame_id: str):
        """A pinhole camera without distortion: ``K`` the 3x3 intrinsic matrix [px]."""
        self._put(("calibration", topic, t, stamp, np.asarray(K, float), int(width), int(height), frame_id))

    def transform(self, topic: str, t: float, parent: str, child: str, p, q_wxyz) -> None:
        """The pose of ``child`` in ``parent``: its position [m] and unit quaternion (w, x, y, z)."""
        self._put(("transform", topic, t, parent, child, [float(v) for v in p], [float(v) for v in q_wxyz]))

    def annotations(self, topic: str, t: float, stamp: float, *, boxes=(), circles=(), texts=()) -> None:
        """Image annotations at ``stamp`` (the image they belong to): ``boxes`` (x0, y0, x1, y1, rgba),
        ``circles`` (u, v, diameter, rgba), ``texts`` (u, v, text) [px]."""
        self._put(("annotations", topic, t, stamp, list(boxes), list(circles), list(texts)))

    def close(self) -> None:
        """Writes what is pending and the file's summary; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._pending.append(None)
        self._wake.set()
        self._thread.join()
        self._writer.close()
        if self._error is not None:
            raise RuntimeError(f"flight log {self.path}: {self._error}") from self._error

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- the worker ---------------------------------------------------------------------------------------

    def _put(self, item, reserved: bool = False) -> None:
        if self._error is not None or self._closed:
            if reserved:
                self._images.release()
            if self._error is not None:
                raise RuntimeError(f"flight log {self.path}: {self._error}") from self._error
            raise RuntimeError(f"flight log {self.path} is closed")
        if item[0] == "image":
            if not reserved:
                self._images.acquire()  # released when the worker has written it
            self._wake.set()
        self._pending.append(item)
        if len(self._pending) >= 256:
            self._wake.set()

    def _work(self) -> None:
        if hasattr(os, "setpriority"):  # Linux: a thread's own niceness; the run's threads go first
            with contextlib.suppress(OSError):
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), NICENESS)
        last_flush = time.monotonic()
        while True:
            self._wake.wait(timeout=min(0.05, self._flush_period))
            self._wake.clear()
            try:
                while self._pending:
                    item = self._pending.popleft()
                    if item is None:
                        return
                    getattr(self, f"_write_{item[0]}")(*item[1:])
                    if item[0] == "image":
                        self._images.release()
                if time.monotonic() - last_flush >= self._flush_period:
                    self._writer.flush()
                    last_flush = time.monotonic()
            except Exception as e:  # noqa: BLE001 - kept, and raised on the run's thread
                self._error = e
                while self._pending:  # nothing more is written; nobody may wait on a slot
                    if (item := self._pending.popleft()) is not None and item[0] == "image":
                        self._images.release()
                return

    def _channel(self, topic: str, kind):
        if topic not in self._channels:
            if kind == "json":
                schema = foxglove.Schema(
                    name=f"ckm{topic.replace('/', '.')}", encoding="jsonschema", data=b'{"type": "object"}'
                )
                self._channels[topic] = foxglove.Channel(
                    topic, schema=schema, message_encoding="json", context=self._context
                )
            else:
                self._channels[topic] = kind(topic, context=self._context)
        return self._channels[topic]

    def _write_attach(self, name, media_type, data) -> None:
        now = time.time_ns()
        self._writer.attach(log_time=now, create_time=now, name=name, media_type=media_type, data=data)

    def _write_metadata(self, name, values) -> None:
        self._writer.write_metadata(name, values)

    def _write_json(self, topic, t, payload) -> None:
        data = json.dumps(plain({"t": t, **payload}), allow_nan=False).encode()
        self._channel(topic, "json").log(data, log_time=nanoseconds(t))

    def _write_image(self, topic, t, stamp, pixels, frame_id, fmt) -> None:
        if fmt == "jpeg":
            bgr = cv2.cvtColor(pixels, cv2.COLOR_RGB2BGR)
            ok, data = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self._jpeg_quality])
            if not ok:
                raise RuntimeError(f"{topic}: the image at t = {t} s did not encode")
            data = data.tobytes()
        else:
            data = png.encode(pixels if pixels.ndim == 3 else millimetres(pixels))
        message = fm.CompressedImage(timestamp=_stamp(stamp), frame_id=frame_id, data=data, format=fmt)
        self._channel(topic, fc.CompressedImageChannel).log(message, log_time=nanoseconds(t))

    def _write_calibration(self, topic, t, stamp, K, width, height, frame_id) -> None:
        P = np.hstack([K, np.zeros((3, 1))])
        message = fm.CameraCalibration(
            timestamp=_stamp(stamp),
            frame_id=frame_id,
            width=width,
            height=height,
            distortion_model="plumb_bob",
            D=[0.0] * 5,
            K=K.reshape(-1).tolist(),
            R=np.eye(3).reshape(-1).tolist(),
            P=P.reshape(-1).tolist(),
        )
        self._channel(topic, fc.CameraCalibrationChannel).log(message, log_time=nanoseconds(t))

    def _write_transform(self, topic, t, parent, child, p, q) -> None:
        message = fm.FrameTransform(
            timestamp=_stamp(t),
            parent_frame_id=parent,
            child_frame_id=child,
            translation=fm.Vector3(x=p[0], y=p[1], z=p[2]),
            rotation=fm.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3]),
        )
        self._channel(topic, fc.FrameTransformChannel).log(message, log_time=nanoseconds(t))

    def _write_annotations(self, topic, t, stamp, boxes, circles, texts) -> None:
        ts = _stamp(stamp)

        def colour(rgba):
            return fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])

        points = [
            fm.PointsAnnotation(
                timestamp=ts,
                type=fm.PointsAnnotationType.LineLoop,
                thickness=2.0,
                outline_color=colour(rgba),
                points=[fm.Point2(x=x, y=y) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))],
            )
            for x0, y0, x1, y1, rgba in boxes
        ]
        rings = [
            fm.CircleAnnotation(
                timestamp=ts,
                position=fm.Point2(x=u, y=v),
                diameter=d,
                thickness=2.0,
                outline_color=colour(rgba),
                fill_color=colour((*rgba[:3], 0.0)),
            )
            for u, v, d, rgba in circles
        ]
        labels = [
            fm.TextAnnotation(
                timestamp=ts,
                position=fm.Point2(x=u, y=v),
                text=text,
                font_size=14.0,
                text_color=fm.Color(r=1, g=1, b=1, a=1),
                background_color=fm.Color(r=0, g=0, b=0, a=0.6),
            )
            for u, v, text in texts
        ]
        message = fm.ImageAnnotations(circles=rings, points=points, texts=labels)
        self._channel(topic, fc.ImageAnnotationsChannel).log(message, log_time=nanoseconds(t))
