"""Tendon mode: slider set-points to the desired state of the sliders' PD actuators."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class SliderActuation(LeafSystem):
    """Turns slider set-points into the [q_d; v_d] that the plant's implicit PD actuators track.

    .. pydrake_system::

        name: SliderActuation
        input_ports:
        - slider_setpoints
        output_ports:
        - desired_state

    ``slider_setpoints`` [m], positive pulls the cable in. The desired velocity is zero: the set-points
    are streamed absolute positions, as on the hardware, and the servo's damping does the rest.
    """

    def __init__(self, num_sliders: int = 9):
        super().__init__()
        self._n = num_sliders
        self._setpoints = self.DeclareVectorInputPort("slider_setpoints", num_sliders)
        self.DeclareVectorOutputPort("desired_state", BasicVector(2 * num_sliders), self._calc)

    def _calc(self, context, output) -> None:
        output.SetFromVector(np.concatenate([self._setpoints.Eval(context), np.zeros(self._n)]))
