"""Pixel noise on a rendered image."""

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ckm_drake.params import require_nonnegative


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
    Drawing 0.9 million normal numbers per frame costs more than rendering it, so a bank of noise images
    (Gaussian, drawn once from ``seed``) is sampled instead: each frame takes one of them at a random
    offset, which keeps the per-pixel statistics and decorrelates consecutive frames. The output is
    computed once per input image (it depends on the inputs only, not on the time).
    """

    BANK_SIZE = 12
    MARGIN = 64

    def __init__(self, std: float, seed: int = 0):
        super().__init__()
        require_nonnegative("std", std, "intensity levels")
        self._std, self._seed = std, seed
        self._bank = None  # drawn on first use, when the image size is known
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

    def _noise(self, height: int, width: int, rng) -> np.ndarray:
        if self._bank is None or self._bank.shape[1:3] != (height + self.MARGIN, width + self.MARGIN):
            bank_rng = np.random.default_rng(self._seed)
            shape = (self.BANK_SIZE, height + self.MARGIN, width + self.MARGIN, 3)
            self._bank = np.zeros((*shape[:3], 4), np.int16)  # no noise on alpha
            self._bank[..., :3] = np.rint(self._std * bank_rng.standard_normal(shape, dtype=np.float32))
        k, dy, dx = rng.integers(self.BANK_SIZE), rng.integers(self.MARGIN), rng.integers(self.MARGIN)
        return self._bank[k, dy : dy + height, dx : dx + width]

    def _calc(self, context, output) -> None:
        image = self._image.Eval(context)
        noisy = ImageRgba8U(image.width(), image.height())
        if self._std > 0 and image.width() > 0:
            rng = np.random.default_rng([self._seed, int(round(self._time.Eval(context)[0] * 1e6))])
            noise = self._noise(image.height(), image.width(), rng)
            noisy.mutable_data[:] = cv2.add(image.data, noise, dtype=cv2.CV_8U)  # saturates at 0 and 255
        else:
            noisy.mutable_data[:] = image.data
        output.set_value(noisy)
