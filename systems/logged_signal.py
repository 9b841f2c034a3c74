"""A logged vector signal played back as the run's events saw it (a flight log's replay)."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import require_positive


class LoggedSignal(LeafSystem):
    """Plays back values logged every ``period`` [s] at offset 0 from a source that changes only at those
    instants (its own updates).

    .. pydrake_system::

        name: LoggedSignal
        output_ports:
        - y0

    A flight recorder's publish event at time t sees what every event at t sees: the value before the
    updates at t. So the logged value at t + period is what the source held from its update at t on.
    This system starts with the first logged value and, at its update at t, takes the one logged at
    t + ``period``: the replayed diagram's events, at t and in between, see what the run's saw.

    ``unrestricted``: update as the source did. A discrete MultibodyPlant's state changes before the
    discrete updates at its step (as an unrestricted update does: a controller's discrete update at t
    sees the new state), a ``TeensySource``'s together with them (a discrete update).
    """

    def __init__(self, times, values, period: float, *, unrestricted: bool = False, tolerance: float = 1e-9):
        super().__init__()
        require_positive("period", period, "s")
        if not len(times):
            raise ValueError("LoggedSignal: no logged values")
        self._times = np.asarray(times, float)
        self._values = np.asarray(values, float).reshape(len(times), -1)
        self._period, self._tolerance, self._unrestricted = period, tolerance, unrestricted
        self._y = self.DeclareDiscreteState(self._values[0])
        if unrestricted:
            self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("y0", self._y)

    def _update(self, context, state) -> None:
        t = context.get_time() + self._period
        k = int(np.searchsorted(self._times, t - self._tolerance))
        if k < len(self._times) and abs(self._times[k] - t) <= self._tolerance:
            values = (
                state.get_mutable_discrete_state(self._y)
                if self._unrestricted
                else state.get_mutable_vector(self._y)
            )
            values.SetFromVector(self._values[k])
