"""A real camera (OpenCV or RealSense driver) as a LeafSystem on the hardware clock."""

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from ckm_drake.images import rgb_to_image
from ckm_drake.params import require_positive


class CameraSource(LeafSystem):
    """Polls a camera driver (``hardware_interface.cameras``) and holds its newest frame in state.

    .. pydrake_system::

        name: CameraSource
        input_ports:
        - enabled (optional)
        output_ports:
        - rgb_image
        - image_time
        - status
        - depth_image (where the driver has depth)

    ``image_time`` [s] is the frame's grab time on the diagram's clock: the driver's monotonic stamp minus
    the monotonic time at which the diagram's clock read zero (taken at the first update, so run the
    diagram at real-time rate 1.0). ``status``: 1 while frames keep coming, 0 when none is new for
    ``max_age`` [s] (a dropped stream, or a video file that ended: the detectors see stale images); a
    log played on the diagram's clock before its first frame or after its last is not.
    ``enabled``: while connected and 0, no new frame is taken (the driver streams on; the detectors rest).
    ``depth_image`` [m] (0: none), aligned with the colour, where the driver says ``has_depth``.
    A driver that says ``clocked`` (a recording, ``LogCamera``) is asked for ``frame_at(t)`` with the
    diagram's time instead, and its stamps are on the diagram's clock already.
    """

    def __init__(self, driver, *, period: float = 1 / 30, max_age: float = 0.5):
        super().__init__()
        require_positive("period", period, "s")
        self._driver = driver
        self._max_age = max_age
        self._image = self.DeclareAbstractState(AbstractValue.Make(ImageRgba8U()))
        self._stamp = self.DeclareDiscreteState([-np.inf])
        self._status = self.DeclareDiscreteState([0.0])
        self._clock_zero = self.DeclareDiscreteState([np.nan])
        self._sequence = self.DeclareDiscreteState([0.0])
        self._enabled = self.DeclareVectorInputPort("enabled", 1)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("rgb_image", self._image)
        self.DeclareStateOutputPort("image_time", self._stamp)
        self.DeclareStateOutputPort("status", self._status)
        self._depth = None
        if getattr(driver, "has_depth", False):
            self._depth = self.DeclareAbstractState(AbstractValue.Make(ImageDepth32F()))
            self.DeclareStateOutputPort("depth_image", self._depth)

    def _update(self, context, state) -> None:
        if getattr(self._driver, "clocked", False):  # a log, played on the diagram's clock
            zero = 0.0
            frame = self._driver.frame_at(context.get_time())
            fresh = self._driver.status in ("ok", "ended")  # its gaps and its end are no dropped stream
        else:
            now = time.monotonic()
            zero = context.get_discrete_state(self._clock_zero).get_value()[0]
            if np.isnan(zero):
                zero = now - context.get_time()
                state.get_mutable_discrete_state(self._clock_zero).SetFromVector([zero])
            frame = self._driver.latest()
            fresh = frame is not None and now - frame.stamp <= self._max_age
        last_seq = context.get_discrete_state(self._sequence).get_value()[0]
        take = not self._enabled.HasValue(context) or self._enabled.Eval(context)[0]
        if take and frame is not None and frame.sequence != last_seq:
            state.get_mutable_abstract_state(self._image).set_value(rgb_to_image(frame.rgb))
            if self._depth is not None and frame.depth is not None:
                depth = ImageDepth32F(frame.depth.shape[1], frame.depth.shape[0])
                depth.mutable_data[:, :, 0] = frame.depth
                state.get_mutable_abstract_state(self._depth).set_value(depth)
            state.get_mutable_discrete_state(self._stamp).SetFromVector([frame.stamp - zero])
            state.get_mutable_discrete_state(self._sequence).SetFromVector([frame.sequence])
        state.get_mutable_discrete_state(self._status).SetFromVector([1.0 if fresh else 0.0])
