"""A flight log's camera frames played back at the instants the run took them (a replay's camera)."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from ckm_drake.images import rgb_to_image
from ckm_drake.params import require_positive


class LoggedCamera(LeafSystem):
    """At each update every ``period`` [s] (offset 0, the camera's instants), takes the frame the run's
    camera took then, if it took one: its colour, its depth and its image time.

    .. pydrake_system::

        name: LoggedCamera
        output_ports:
        - rgb_image
        - image_time
        - depth_image

    ``frames``: the log's frames, (t [s], image_time [s], load) in time order, ``load()`` giving (RGB
    uint8, depth float32 [m] or None); ``initial_time``: the image time before the first frame (the
    run's camera's initial state, with an empty image). A frame taken at the camera's update at t is
    logged at t + ``period``: the recorder's publish events see what events see, the state before the
    updates at their instant (``LoggedSignal`` says more).
    """

    def __init__(self, frames, initial_time: float, period: float, tolerance: float = 1e-9):
        super().__init__()
        require_positive("period", period, "s")
        self._times = np.array([f[0] for f in frames], float)
        self._frames = frames
        self._period, self._tolerance = period, tolerance
        self._rgb = self.DeclareAbstractState(AbstractValue.Make(ImageRgba8U()))
        self._depth = self.DeclareAbstractState(AbstractValue.Make(ImageDepth32F()))
        self._stamp = self.DeclareDiscreteState([initial_time])
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("rgb_image", self._rgb)
        self.DeclareStateOutputPort("image_time", self._stamp)
        self.DeclareStateOutputPort("depth_image", self._depth)

    def _update(self, context, state) -> None:
        t = context.get_time() + self._period
        k = int(np.searchsorted(self._times, t - self._tolerance))
        if k >= len(self._times) or abs(self._times[k] - t) > self._tolerance:
            return
        _, image_time, load = self._frames[k]
        rgb, depth = load()
        if rgb is not None:
            state.get_mutable_abstract_state(self._rgb).set_value(rgb_to_image(rgb))
        if depth is not None:
            image = ImageDepth32F(depth.shape[1], depth.shape[0])
            image.mutable_data[:, :, 0] = depth
            state.get_mutable_abstract_state(self._depth).set_value(image)
        state.get_mutable_discrete_state(self._stamp).SetFromVector([image_time])
