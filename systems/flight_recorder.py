"""Logs a run to its flight log (``ckm_drake/flight_log``) from publish events: it never changes the run."""

import dataclasses
import zlib
from collections.abc import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from ckm_drake import flight_log
from ckm_drake.images import image_to_rgb
from ckm_drake.params import require_positive


@dataclasses.dataclass
class Stream:
    """One input, logged every ``period`` [s] at ``offset``: a vector port of ``size``, or with a ``model``
    an abstract one. ``to_json(value)`` makes its message (default ``{"value": [...]}``); with ``frames``
    = (parent, child) a RigidTransform is logged as a Foxglove FrameTransform instead."""

    name: str
    topic: str
    period: float
    offset: float = 0.0
    size: int | None = None
    model: object = None
    to_json: Callable | None = None
    frames: tuple[str, str] | None = None


@dataclasses.dataclass
class CameraStream:
    """The camera's frames, each logged once, when its ``image_time`` changes (checked every ``period``
    at offset 0: the camera's own instants): colour, depth (with ``depth``), the calibration and
    ``/camera0/frame`` (the exact times, and the CRC-32 of the RGB pixels the run saw). With ``rendered``
    the colour logged is a simulated camera's image before its noise (``rendered_rgb_image``), the noise
    being a function of its seed and the image time (``ckm_drake.image_noise``)."""

    period: float
    K: np.ndarray
    width: int
    height: int
    depth: bool = False
    frame_id: str = "C"
    rendered: bool = False


@dataclasses.dataclass
class AnnotationStream:
    """What the perception found, drawn on the image it came from: ``convert(values)`` takes a dict of the
    ``inputs`` (name: model value) and returns (image time, boxes, circles, texts) (see
    ``FlightLogWriter.annotations``) or None; logged when that image time changes."""

    inputs: dict[str, object]
    convert: Callable
    period: float
    offset: float = 0.0
    topic: str = flight_log.ANNOTATIONS


class FlightRecorder(LeafSystem):
    """Hands its inputs to a ``FlightLogWriter``.

    .. pydrake_system::

        name: FlightRecorder
        input_ports:
        - (one per Stream, named as it)
        - rgb_image (with a CameraStream)
        - image_time (with a CameraStream)
        - depth_image (with a CameraStream with depth)
        - rendered_rgb_image (with a CameraStream of a rendered image)
        - (one per AnnotationStream input)

    Publish events only: each sees what the events at its instant see, the state before their updates.
    What it remembers (the image times already written) is what the file holds, not
    the run's state; an initialization event clears it.
    """

    def __init__(self, writer, streams: list[Stream], camera: CameraStream | None = None, annotations=()):
        super().__init__()
        self._writer = writer
        self._written: dict = {}
        for stream in streams:
            require_positive(f"{stream.name} period", stream.period, "s")
            if stream.model is None:
                port = self.DeclareVectorInputPort(stream.name, stream.size)
            else:
                port = self.DeclareAbstractInputPort(stream.name, AbstractValue.Make(stream.model))
            self.DeclarePeriodicPublishEvent(
                stream.period, stream.offset, self._stream_publisher(stream, port)
            )
        self._camera = camera
        if camera is not None:
            self._rgb = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
            self._time = self.DeclareVectorInputPort("image_time", 1)
            if camera.rendered:
                self._rendered = self.DeclareAbstractInputPort(
                    "rendered_rgb_image", AbstractValue.Make(ImageRgba8U())
                )
            if camera.depth:
                self._depth = self.DeclareAbstractInputPort(
                    "depth_image", AbstractValue.Make(ImageDepth32F())
                )
            self.DeclarePeriodicPublishEvent(camera.period, 0.0, self._publish_frame)
        for k, stream in enumerate(annotations):
            ports = {
                name: self.DeclareAbstractInputPort(name, AbstractValue.Make(model))
                for name, model in stream.inputs.items()
            }
            self.DeclarePeriodicPublishEvent(
                stream.period, stream.offset, self._annotation_publisher(k, stream, ports)
            )
        self.DeclareInitializationPublishEvent(self._initialize)

    def _initialize(self, context) -> None:
        self._written.clear()
        if self._camera is not None:
            stamp = float(self._time.Eval(context)[0])
            self._written["camera"] = stamp
            self._writer.json(flight_log.FRAME, context.get_time(), {"image_time": stamp, "initial": True})

    def _stream_publisher(self, stream: Stream, port):
        def publish(context) -> None:
            value = port.Eval(context)
            t = context.get_time()
            if stream.frames is not None:
                X: RigidTransform = value
                q = X.rotation().ToQuaternion()
                self._writer.transform(stream.topic, t, *stream.frames, X.translation(), q.wxyz())
                return
            message = stream.to_json(value) if stream.to_json else {"value": np.asarray(value).tolist()}
            self._writer.json(stream.topic, t, message)

        return publish

    def _publish_frame(self, context) -> None:
        stamp = float(self._time.Eval(context)[0])
        if stamp == self._written.get("camera"):
            return
        self._written["camera"] = stamp
        t, cam, w = context.get_time(), self._camera, self._writer
        seen = self._rgb.Eval(context)
        frame = {"image_time": stamp, "colour": seen.width() > 0}
        if seen.width() > 0:
            seen_rgb = image_to_rgb(seen)
            logged = image_to_rgb(self._rendered.Eval(context)) if cam.rendered else seen_rgb
            depth = self._depth.Eval(context) if cam.depth else None
            depth = depth.data[:, :, 0] if depth is not None and depth.width() > 0 else None
            if not w.frame(t, stamp, logged, depth, cam.frame_id):
                w.json(flight_log.DROPPED, t, {"image_time": stamp, "dropped": w.dropped_frames})
                return  # the encoder is behind, on the wall clock: this frame is not in the log
            frame["crc32"] = zlib.crc32(np.ascontiguousarray(seen_rgb))
        w.calibration(flight_log.CALIBRATION, t, stamp, cam.K, cam.width, cam.height, cam.frame_id)
        w.json(flight_log.FRAME, t, frame)

    def _annotation_publisher(self, k: int, stream: AnnotationStream, ports: dict):
        def publish(context) -> None:
            found = stream.convert({name: port.Eval(context) for name, port in ports.items()})
            if found is None or found[0] == self._written.get(("annotations", k)):
                return
            self._written[("annotations", k)] = found[0]
            stamp, boxes, circles, texts = found
            self._writer.annotations(
                stream.topic, context.get_time(), stamp, boxes=boxes, circles=circles, texts=texts
            )

        return publish
