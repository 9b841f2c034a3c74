"""The eye-in-hand tracking point (the paper's second step after YOLO), its depth and the wall's normal."""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from ckm_drake.images import image_to_rgb
from ckm_drake.params import require_positive
from ckm_drake.servo import CameraIntrinsics
from ckm_drake.target_measurement import TargetMeasurement, measure_target
from ckm_drake.tool_mask import distance_to, tool_silhouette
from ckm_drake.yolo import Detection
from systems.yolo_detector import DetectionResult


@dataclasses.dataclass(frozen=True)
class ToolView:
    """The tool's silhouette the tracker paints over: the nominal one until a frame with depth refines it."""

    mask: np.ndarray
    clear: np.ndarray
    """Each pixel's distance to ``mask`` [px]."""
    refined: bool = False


class TargetTracker(LeafSystem):
    """Each frame, from the best detection of ``target`` ('socket' or 'plug'), the tracking point, its depth,
    the slots' roll and the wall's normal (``ckm_drake.target_measurement``).

    .. pydrake_system::

        name: TargetTracker
        input_ports:
        - rgb_image
        - depth_image (optional)
        - detections
        - image_time (optional)
        output_ports:
        - target

    ``detections``: the YoloDetector's (with the image time they belong to), each result used once: on
    the first image at or after it, later ones coast on the target's features (below), as when YOLO misses
    (a detector slower than the camera, or one run on every few frames). ``image_time``: the colour image's
    time, which stamps the measurement (unconnected: the detections'). ``depth_image``: the aligned
    depth [m], 0 where there is none; unconnected, depth comes from the features' size. ``target``: a
    TargetMeasurement, not valid when there is no detection.

    ``mask``: an optional (H, W) bool image of what the camera sees of the robot's own tool (the plug in the
    jaws, which rides with the camera) at its nominal grip: painted over with the box's median colour
    before the slots are searched for, so that a slot next to it does not merge with its dark silhouette;
    a slot it hides in part is measured from its free end (``find_slots``). The first frame with a
    detection and a depth image makes it the tool as that frame sees it: what has no depth (nearer than
    ``min_range``, the depth image's [m]) next to the nominal silhouette (``ckm_drake.tool_mask``).

    A target that YOLO misses for a frame (close up, cut by the image's edge or half hidden by the plug in
    the jaws) is still tracked by its own features (a socket's slots, a plug's back face in the depth
    image or, nearer than its range, by the face's colour), searched for inside the last frame's box grown
    by a third, for as long as they are found in frames no more than ``coast`` seconds apart. A plug's
    face (``TargetMeasurement.face``) missed for a frame is kept that long and looked for again. The image
    last measured (the camera rests) is not measured again.
    """

    def __init__(self, intrinsics: CameraIntrinsics, target: str, plug_width: float, *, period: float,
                 offset: float = 2e-4, coast: float = 1.0, mask=None, min_range: float = 0.0):  # fmt: skip
        super().__init__()
        require_positive("period", period, "s")
        if target not in ("socket", "plug"):
            raise ValueError(f"target = {target!r}; allowed: 'socket', 'plug'")
        self._intrinsics, self._target, self._plug_width = intrinsics, target, plug_width
        self._coast, self._min_range = coast, min_range
        self._nominal = None if mask is None else np.asarray(mask, bool)
        self._rgb = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._detections = self.DeclareAbstractInputPort("detections", AbstractValue.Make(DetectionResult()))
        self._image_time = self.DeclareVectorInputPort("image_time", 1)
        self._state = self.DeclareAbstractState(AbstractValue.Make(TargetMeasurement()))
        self._boxes_used = self.DeclareDiscreteState([-np.inf])  # the image time of the detections last used
        self._tool = None  # the tool's silhouette, with a mask only
        if mask is not None:
            tool = ToolView(self._nominal, distance_to(self._nominal))
            self._tool = self.DeclareAbstractState(AbstractValue.Make(tool))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("target", self._state)

    def _update(self, context, state) -> None:
        result: DetectionResult = self._detections.Eval(context)
        # The image measured: its own time where given, else the one the detections belong to.
        now = result.image_time
        if self._image_time.HasValue(context):
            now = float(self._image_time.Eval(context)[0])
        last: TargetMeasurement = context.get_abstract_state(self._state).get_value()
        if now == last.time:
            return  # no new image (the camera rests): the last measurement stands
        new_boxes = result.image_time > context.get_discrete_state(self._boxes_used).get_value()[0]
        state.get_mutable_discrete_state(self._boxes_used).SetFromVector([result.image_time])
        best = max(
            (d for d in (result.detections if new_boxes else ()) if d.class_name == self._target),
            key=lambda d: d.score,
            default=None,
        )
        measurement = TargetMeasurement(time=now)
        face = last.face if last.face and now - last.face.time <= self._coast else None
        coasting = best is None and (last.found or face is not None) and now - last.time <= self._coast
        last_box = last.box if np.all(np.isfinite(last.box)) else face.extent if face else last.box
        if coasting:  # YOLO missed it: the slots or the plug's face, near where they were, carry the track
            x0, y0, x1, y1 = last_box
            w, h = (x1 - x0) / 3, (y1 - y0) / 3
            best = Detection(np.array([x0 - w, y0 - h, x1 + w, y1 + h]), -1, self._target, 0.0)
        if best is not None:
            rgb = image_to_rgb(self._rgb.Eval(context))
            depth = self._depth.Eval(context).data[:, :, 0] if self._depth.HasValue(context) else None
            tool = None if self._tool is None else context.get_abstract_state(self._tool).get_value()
            if tool is not None and not tool.refined and depth is not None:
                seen = tool_silhouette(self._nominal, depth, clear=tool.clear)  # the nominal's, until refined
                if seen is not None:
                    tool = ToolView(seen, distance_to(seen), refined=True)
                    state.get_mutable_abstract_state(self._tool).set_value(tool)
            masked = tool is not None and tool.mask.shape == rgb.shape[:2]
            if masked:
                x0, y0, x1, y1 = np.clip(best.box, 0, [rgb.shape[1], rgb.shape[0]] * 2).astype(int)
                patch = rgb[y0:y1, x0:x1][~tool.mask[y0:y1, x0:x1]]
                if len(patch):
                    rgb[tool.mask] = np.median(patch, axis=0).astype(np.uint8)
            measurement = measure_target(
                rgb,
                depth,
                self._intrinsics,
                best,
                now,
                self._target,
                self._plug_width,
                clear=tool.clear if masked else None,
                half_length=last.half_length,
                min_range=self._min_range,
                face=face,
            )
            if coasting:
                if measurement.found:  # the last box, moved with what was found
                    moved = measurement.pixel - (
                        last.pixel if last.found else (face.extent[:2] + face.extent[2:]) / 2
                    )
                    measurement = dataclasses.replace(
                        measurement, box=np.asarray(last_box, float) + np.tile(moved, 2)
                    )
                else:
                    measurement = TargetMeasurement(time=now)
        if measurement.face is None and face is not None:  # a face missed for a frame is looked for again
            measurement = dataclasses.replace(measurement, face=face)
        half = measurement.half_length  # whole slots beside the tool: its running mean, kept across misses
        if np.isfinite(last.half_length):
            half = last.half_length if not np.isfinite(half) else 0.8 * last.half_length + 0.2 * half
        measurement = dataclasses.replace(measurement, half_length=half)
        state.get_mutable_abstract_state(self._state).set_value(measurement)
