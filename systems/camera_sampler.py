"""Holds a rendered camera image at the camera's frame rate, with the time it was taken."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ckm_drake.params import require_positive


class CameraSampler(LeafSystem):
    """Samples ``rgb_image`` every ``period`` seconds (rendering it then) and holds it with its time.

    .. pydrake_system::

        name: CameraSampler
        input_ports:
        - rgb_image
        - enabled (optional)
        output_ports:
        - rgb_image
        - image_time

    ``enabled``: while connected and 0, no image is taken (none rendered): the last one and its time are held.

    Written because ``RgbdSensorDiscrete.image_time_output_port()`` returns the body pose in drake 1.58.
    """

    def __init__(self, period: float):
        super().__init__()
        require_positive("period", period, "s")
        self._input = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
        self._enabled = self.DeclareVectorInputPort("enabled", 1)
        self._image = self.DeclareAbstractState(AbstractValue.Make(ImageRgba8U()))
        self._time = self.DeclareDiscreteState([-1.0])
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("rgb_image", self._image)
        self.DeclareStateOutputPort("image_time", self._time)

    def _update(self, context, state) -> None:
        if self._enabled.HasValue(context) and not self._enabled.Eval(context)[0]:
            return
        state.get_mutable_abstract_state(self._image).set_value(self._input.Eval(context))
        state.get_mutable_discrete_state(self._time).SetFromVector([context.get_time()])
