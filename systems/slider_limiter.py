"""Slider targets to set-points within the sliders' travel and rate limit (what the cable mapper applies)."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import SliderParams, require_positive


class SliderLimiter(LeafSystem):
    """Moves its set-points towards ``slider_targets`` each ``period`` [s], within home +/- travel and at
    most ``max_rate`` [m/s], from home.

    .. pydrake_system::

        name: SliderLimiter
        input_ports:
        - slider_targets
        output_ports:
        - slider_setpoints
    """

    def __init__(self, sliders: SliderParams, *, period: float = 0.01, max_rate: float = 0.05):
        super().__init__()
        require_positive("period", period, "s")
        require_positive("max_rate", max_rate, "m/s")
        self._sliders, self._max_step = sliders, max_rate * period
        self._targets = self.DeclareVectorInputPort("slider_targets", 9)
        self._setpoints = self.DeclareDiscreteState(np.asarray(sliders.home, float).copy())
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("slider_setpoints", self._setpoints)

    def _update(self, context, state) -> None:
        previous = context.get_discrete_state(self._setpoints).get_value()
        limited = self._sliders.step_towards(previous, self._targets.Eval(context), self._max_step)
        state.get_mutable_vector(self._setpoints).SetFromVector(limited)
