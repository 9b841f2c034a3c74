"""Pixel noise on a rendered image."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U


class ImageNoise(LeafSystem):
    """Adds zero-mean Gaussian noise of ``std`` intensity levels to each colour channel.

    .. pydrake_system::

        name: ImageNoise
        input_ports:
        - rgb_image
        - image_time
        output_ports:
        - rgb_image

    The noise is a function of (``seed``, image time), so a run is reproducible and each frame differs.
    """

    def __init__(self, std: float, seed: int = 0):
        super().__init__()
        if not (np.isfinite(std) and std >= 0):
            raise ValueError(f"std = {std}; allowed: >= 0 intensity levels")
        self._std, self._seed = std, seed
        self._image = self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U()))
        self._time = self.DeclareVectorInputPort("image_time", 1)
        self.DeclareAbstractOutputPort("rgb_image", lambda: AbstractValue.Make(ImageRgba8U()), self._calc)

    def _calc(self, context, output) -> None:
        image = self._image.Eval(context)
        noisy = ImageRgba8U(image.width(), image.height())
        data = np.array(image.data, dtype=np.float32)
        if self._std > 0 and image.width() > 0:
            rng = np.random.default_rng([self._seed, int(round(self._time.Eval(context)[0] * 1e6))])
            data[:, :, :3] += rng.normal(0.0, self._std, data[:, :, :3].shape).astype(np.float32)
        noisy.mutable_data[:] = np.clip(np.rint(data), 0, 255).astype(np.uint8)
        output.set_value(noisy)
