"""The eye-in-hand tracking point (the paper's second step after YOLO), its depth and the wall's normal."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from ckm_drake.images import image_to_rgb
from ckm_drake.params import require_positive
from ckm_drake.servo import CameraIntrinsics
from ckm_drake.target_measurement import TargetMeasurement, measure_target
from systems.yolo_detector import DetectionResult


class TargetTracker(LeafSystem):
    """Each frame, from the best detection of ``target`` ('socket' or 'plug'), the tracking point, its depth,
    the slots' roll and the wall's normal (``ckm_drake.target_measurement``).

    .. pydrake_system::

        name: TargetTracker
        input_ports:
        - rgb_image
        - depth_image (optional)
        - detections
        output_ports:
        - target

    ``detections``: the YoloDetector's (with the image time they belong to). ``depth_image``: the aligned
    depth [m], 0 where there is none; unconnected, depth comes from the features' size. ``target``: a
    TargetMeasurement, not valid when there is no detection.
    """

    def __init__(self, intrinsics: CameraIntrinsics, target: str, plug_width: float, *, period: float,
                 offset: float = 2e-4):  # fmt: skip
        super().__init__()
        require_positive("period", period, "s")
        if target not in ("socket", "plug"):
            raise ValueError(f"target = {target!r}; allowed: 'socket', 'plug'")
        self._intrinsics, self._target, self._plug_width = intrinsics, target, plug_width
        self._rgb = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._detections = self.DeclareAbstractInputPort("detections", AbstractValue.Make(DetectionResult()))
        self._state = self.DeclareAbstractState(AbstractValue.Make(TargetMeasurement()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("target", self._state)

    def _update(self, context, state) -> None:
        result: DetectionResult = self._detections.Eval(context)
        best = max(
            (d for d in result.detections if d.class_name == self._target),
            key=lambda d: d.score,
            default=None,
        )
        measurement = TargetMeasurement(time=result.image_time)
        if best is not None:
            image = self._rgb.Eval(context)
            depth = self._depth.Eval(context).data[:, :, 0] if self._depth.HasValue(context) else None
            measurement = measure_target(
                image_to_rgb(image),
                depth,
                self._intrinsics,
                best,
                result.image_time,
                self._target,
                self._plug_width,
            )
        state.get_mutable_abstract_state(self._state).set_value(measurement)
