"""Image-based visual servo: point features to a camera twist (paper eq. 28-30)."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import require_positive
from ckm_drake.servo import FeatureMeasurement, IbvsLaw, ServoError


class IbvsServo(LeafSystem):
    """Computes V_C = L^+ (-lambda e + ds*/dt) at a fixed rate and holds it until the next update.

    .. pydrake_system::

        name: IbvsServo
        input_ports:
        - features
        - desired_features
        - desired_feature_rates (optional)
        - depths
        output_ports:
        - V_C
        - tracking

    ``features``: a FeatureMeasurement (pixels, image time, valid). ``desired_features`` (2N) [px],
    ``desired_feature_rates`` (2N) [px/s], zero if unconnected; ``depths`` (N) [m] of the points.
    ``V_C``: [v; omega] in the camera frame [m/s, rad/s]. ``tracking``: 1 when the twist comes from a
    fresh, valid measurement, else 0 and the twist is zero (a missing or stale detection never leaves an
    old command running). A measurement is stale when older than ``max_age`` [s].
    """

    def __init__(self, law: IbvsLaw, num_points: int, period: float = 1 / 30, max_age: float = 0.2):
        super().__init__()
        require_positive("period", period, "s")
        self._law = law
        self._n = num_points
        self._max_age = max_age
        self._features = self.DeclareAbstractInputPort("features", AbstractValue.Make(FeatureMeasurement()))
        self._desired = self.DeclareVectorInputPort("desired_features", 2 * num_points)
        self._desired_rates = self.DeclareVectorInputPort("desired_feature_rates", 2 * num_points)
        self._depths = self.DeclareVectorInputPort("depths", num_points)
        self._twist_state = self.DeclareDiscreteState(6)
        self._tracking_state = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("V_C", self._twist_state)
        self.DeclareStateOutputPort("tracking", self._tracking_state)

    def _update(self, context, discrete_state) -> None:
        m: FeatureMeasurement = self._features.Eval(context)
        fresh = m.valid and context.get_time() - m.time <= self._max_age and len(m.pixels) == self._n
        twist = np.zeros(6)
        if fresh:
            rates = self._desired_rates.Eval(context) if self._desired_rates.HasValue(context) else None
            try:
                twist = self._law.twist(
                    m.pixels, self._desired.Eval(context), self._depths.Eval(context), desired_rates=rates
                )
            except ServoError:
                fresh = False
        discrete_state.get_mutable_vector(self._twist_state).SetFromVector(twist)
        discrete_state.get_mutable_vector(self._tracking_state).SetFromVector([1.0 if fresh else 0.0])
