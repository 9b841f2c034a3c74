"""The Teensy's status frames into the diagram's state."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import require_positive
from hardware_interface.protocol import Fault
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
    ``link_ok``: 1 while status frames younger than ``max_age`` [s] arrive, the device is enabled and no
    WATCHDOG or ESTOP fault is latched, else 0 (a lost link or a stopped robot: the run must stop). A refused
    set-point (OUT_OF_TRAVEL, TOO_FAST) clears at the next accepted one; it shows in ``faults`` only.
    ``max_age`` is twice the device's watchdog time: a PC that stalls for less than that is caught by the
    device itself, and a status merely delayed by a busy PC does not end the run.
    """

    def __init__(self, link: TeensyLink, *, period: float = 0.01, max_age: float = 0.5):
        super().__init__()
        require_positive("period", period, "s")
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
        ok = (
            status is not None
            and age <= self._max_age
            and status.enabled
            and not status.faults & (Fault.WATCHDOG | Fault.ESTOP)
        )
        state.get_mutable_vector(self._ok).SetFromVector([1.0 if ok else 0.0])
