"""The Teensy's status frames into the diagram's state."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from hardware_interface.teensy_link import TeensyLink


class TeensySource(LeafSystem):
    """Copies the newest status into discrete state at a fixed rate.

    .. pydrake_system::

        name: TeensySource
        output_ports:
        - slider_status
        - faults
        - link_ok

    ``slider_status``: the measured slider positions [m] (9). ``faults``: the device's fault bits.
    ``link_ok``: 1 while status frames younger than ``max_age`` [s] arrive and no fault is latched, else
    0 (a lost link or a fault: the controller must stop).
    """

    def __init__(self, link: TeensyLink, *, period: float = 0.01, max_age: float = 0.1):
        super().__init__()
        if not period > 0:
            raise ValueError(f"period = {period}; allowed: > 0 s")
        self._link, self._max_age = link, max_age
        self._positions = self.DeclareDiscreteState(9)
        self._faults = self.DeclareDiscreteState(1)
        self._ok = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("slider_status", self._positions)
        self.DeclareStateOutputPort("faults", self._faults)
        self.DeclareStateOutputPort("link_ok", self._ok)

    def _update(self, context, state) -> None:
        status, age = self._link.status()
        if status is not None:
            state.get_mutable_vector(self._positions).SetFromVector(np.asarray(status.positions))
            state.get_mutable_vector(self._faults).SetFromVector([float(status.faults)])
        ok = status is not None and age <= self._max_age and status.faults == 0 and status.enabled
        state.get_mutable_vector(self._ok).SetFromVector([1.0 if ok else 0.0])
