"""Streams slider set-points and the valve command to the Teensy (a publish event: the side effect)."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import SliderParams, require_positive
from hardware_interface.teensy_link import TeensyLink


class TeensySink(LeafSystem):
    """Sends the absolute set-points at a fixed rate; clamps them to the travel first and counts clamps.

    .. pydrake_system::

        name: TeensySink
        input_ports:
        - slider_setpoints
        - valve (optional)

    ``slider_setpoints`` [m] (9), ``valve``: > 0.5 opens the gripper's air valve. The device refuses
    set-points outside its travel or more than 20 mm from where a slider is (a jump); the clamp here to the
    robot's slider range (``RobotParams.sliders``, the CableMapper's too) keeps an out-of-range command from
    getting that far, and the CableMapper upstream limits the rate. The
    robot is enabled by the caller; set-points sent while it is disabled are ignored by the device.
    """

    def __init__(self, link: TeensyLink, sliders: SliderParams, *, period: float = 0.01):
        super().__init__()
        require_positive("period", period, "s")
        self._link, self._sliders = link, sliders
        self.clamped_count = 0  # an I/O counter, read by the run's log
        self._setpoints = self.DeclareVectorInputPort("slider_setpoints", 9)
        self._valve = self.DeclareVectorInputPort("valve", 1)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context) -> None:
        s = self._setpoints.Eval(context)
        clamped = self._sliders.clamp(s)
        if np.any(clamped != s):
            self.clamped_count += 1
        valve = bool(self._valve.Eval(context)[0] > 0.5) if self._valve.HasValue(context) else False
        self._link.send_setpoint(clamped, valve)
