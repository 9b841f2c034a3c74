"""The YOLO detector as a LeafSystem: synchronous for simulation, a worker thread for the hardware clock."""

import dataclasses
import threading

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ckm_drake.images import image_to_rgb
from ckm_drake.params import require_positive
from ckm_drake.servo import FeatureMeasurement
from ckm_drake.yolo import Detection, YoloModel, tracking_point


@dataclasses.dataclass(frozen=True)
class DetectionResult:
    detections: tuple[Detection, ...] = ()
    image_time: float = -np.inf
    """When the image these detections belong to was taken [s]."""


class _Worker:
    """Runs the model on the newest submitted image; keeps the newest result (an I/O handle)."""

    def __init__(self, model: YoloModel):
        self._model = model
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._pending = None
        self._result = DetectionResult()
        self._busy = False
        threading.Thread(target=self._loop, daemon=True, name="yolo-worker").start()

    def submit(self, rgb: np.ndarray, stamp: float) -> None:
        with self._lock:
            if not self._busy:
                self._pending = (rgb, stamp)
                self._wake.notify()

    def result(self) -> DetectionResult:
        with self._lock:
            return self._result

    def _loop(self) -> None:
        while True:
            with self._lock:
                while self._pending is None:
                    self._wake.wait()
                rgb, stamp = self._pending
                self._pending, self._busy = None, True
            detections = tuple(self._model.detect(rgb))
            with self._lock:
                self._result, self._busy = DetectionResult(detections, stamp), False


class YoloDetector(LeafSystem):
    """Detects objects and reports the tracking point (box centre) of ``target_class``.

    .. pydrake_system::

        name: YoloDetector
        input_ports:
        - rgb_image
        - image_time (optional)
        output_ports:
        - detections
        - features

    ``detections``: a DetectionResult (boxes in image pixels, classes, scores, and the time of the image
    they belong to). ``features``: a FeatureMeasurement with the tracking point of the best detection of
    ``target_class`` (not valid when there is none). ``mode="sync"`` runs the network in the update event
    (deterministic, for simulation); ``mode="thread"`` hands the newest image to a worker thread and
    publishes its newest finished result, so a slow network never stalls the diagram on the hardware clock.
    ``offset`` [s] after the camera's frame instants, the update sees that frame (at 0, the one before).
    An image whose ``image_time`` is that of the last result is not detected again.
    """

    def __init__(
        self,
        model: YoloModel,
        target_class: str,
        *,
        period: float = 0.1,
        mode: str = "sync",
        offset: float = 0.0,
    ):
        super().__init__()
        model.class_id(target_class)  # raises for an unknown class name
        if mode not in ("sync", "thread"):
            raise ValueError(f"mode = {mode!r}; allowed: 'sync', 'thread'")
        require_positive("period", period, "s")
        self._model, self._target, self._mode = model, target_class, mode
        self._worker = _Worker(model) if mode == "thread" else None
        self._image = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
        self._time = self.DeclareVectorInputPort("image_time", 1)
        self._state = self.DeclareAbstractState(AbstractValue.Make(DetectionResult()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("detections", self._state)
        self.DeclareAbstractOutputPort(
            "features",
            lambda: AbstractValue.Make(FeatureMeasurement()),
            self._calc_features,
            prerequisites_of_calc={self.abstract_state_ticket(self._state)},
        )

    def _update(self, context, state) -> None:
        image = self._image.Eval(context)
        stamp = float(self._time.Eval(context)[0]) if self._time.HasValue(context) else context.get_time()
        last: DetectionResult = context.get_abstract_state(self._state).get_value()
        if image.width() == 0 or (self._time.HasValue(context) and stamp == last.image_time):
            return  # no image yet, or none new (the camera rests): the last result stands
        rgb = image_to_rgb(image)
        if self._worker is None:
            result = DetectionResult(tuple(self._model.detect(rgb)), stamp)
        else:
            self._worker.submit(rgb, stamp)
            result = self._worker.result()
        state.get_mutable_abstract_state(self._state).set_value(result)

    def _calc_features(self, context, output) -> None:
        result: DetectionResult = context.get_abstract_state(self._state).get_value()
        point = tracking_point(list(result.detections), self._target)
        if point is None:
            output.set_value(FeatureMeasurement(time=result.image_time))
        else:
            output.set_value(FeatureMeasurement(point[0].reshape(1, 2), result.image_time, True, point[1]))
