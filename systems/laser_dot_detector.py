"""The laser-dot detector as a LeafSystem."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ckm_drake.images import image_to_rgb
from ckm_drake.laser_dot import LaserDotConfig, detect_laser_dot
from ckm_drake.params import require_positive
from ckm_drake.servo import FeatureMeasurement


class LaserDotDetector(LeafSystem):
    """Finds the laser dot in each new image at a fixed rate (synchronous, deterministic).

    .. pydrake_system::

        name: LaserDotDetector
        input_ports:
        - rgb_image
        - image_time (optional)
        output_ports:
        - features

    ``rgb_image``: ImageRgba8U. ``image_time`` [s]: when the image was taken (the context time if
    unconnected). ``offset`` [s] places the update after the camera's within each period.
    ``features``: a FeatureMeasurement with one point (the dot's sub-pixel centre), the image time,
    ``valid`` and the ``confidence``; not valid with no dot, two dots or only glare.
    """

    def __init__(self, period: float = 1 / 30, config: LaserDotConfig | None = None, offset: float = 0.0):
        super().__init__()
        require_positive("period", period, "s")
        self._config = config or LaserDotConfig()
        self._image = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
        self._time = self.DeclareVectorInputPort("image_time", 1)
        self._state = self.DeclareAbstractState(AbstractValue.Make(FeatureMeasurement()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("features", self._state)

    def _update(self, context, state) -> None:
        image = self._image.Eval(context)
        stamp = self._time.Eval(context)[0] if self._time.HasValue(context) else context.get_time()
        if image.width() == 0:
            state.get_mutable_abstract_state(self._state).set_value(FeatureMeasurement(time=stamp))
            return
        dot = detect_laser_dot(image_to_rgb(image), self._config)
        m = FeatureMeasurement(np.asarray(dot.center).reshape(1, 2), float(stamp), dot.valid, dot.confidence)
        state.get_mutable_abstract_state(self._state).set_value(m)
