"""Pixel noise on a rendered image."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ckm_drake.image_noise import ColourNoise


class ImageNoise(LeafSystem):
    """Adds a ``ColourNoise`` (zero-mean Gaussian noise of ``std`` intensity levels on each colour channel,
    a function of (``seed``, image time)) to the image.

    .. pydrake_system::

        name: ImageNoise
        input_ports:
        - rgb_image
        - image_time
        output_ports:
        - rgb_image

    The output is computed once per input image (it depends on the inputs only, not on the time).
    """

    def __init__(self, std: float, seed: int = 0):
        super().__init__()
        self._noise = ColourNoise(std, seed)
        self._image = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
        self._time = self.DeclareVectorInputPort("image_time", 1)
        self.DeclareAbstractOutputPort(
            "rgb_image",
            lambda: AbstractValue.Make(ImageRgba8U()),
            self._calc,
            # Only the inputs: else every time step would draw the frame's noise again (the detector and
            # the tracker read it at different instants of the frame).
            prerequisites_of_calc={self._image.ticket(), self._time.ticket()},
        )

    def _calc(self, context, output) -> None:
        image = self._image.Eval(context)
        noisy = ImageRgba8U(image.width(), image.height())
        noisy.mutable_data[:] = self._noise.apply(image.data, self._time.Eval(context)[0])
        output.set_value(noisy)
