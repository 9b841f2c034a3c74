"""A simulated camera's pixel noise, as a function of (seed, image time): the same frame gets the same noise
wherever it is drawn (the simulated camera, a replay, a log played as a camera)."""

import cv2
import numpy as np

from ckm_drake.params import require_nonnegative


class ColourNoise:
    """Zero-mean Gaussian noise of ``std`` intensity levels on each colour channel (none on alpha).

    Drawing 0.9 million normal numbers per frame costs more than rendering it, so a bank of noise images
    (Gaussian, drawn once from ``seed``) is sampled instead: each frame takes one of them at an offset drawn
    from (``seed``, its image time in microseconds), which keeps the per-pixel statistics and decorrelates
    consecutive frames."""

    BANK_SIZE = 12
    MARGIN = 64

    def __init__(self, std: float, seed: int = 0):
        require_nonnegative("std", std, "intensity levels")
        self.std, self.seed = float(std), int(seed)
        self._bank = None  # drawn on first use, when the image size is known

    def _noise(self, height: int, width: int, rng) -> np.ndarray:
        if self._bank is None or self._bank.shape[1:3] != (height + self.MARGIN, width + self.MARGIN):
            bank_rng = np.random.default_rng(self.seed)
            shape = (self.BANK_SIZE, height + self.MARGIN, width + self.MARGIN, 3)
            self._bank = np.zeros((*shape[:3], 4), np.int16)  # no noise on alpha
            self._bank[..., :3] = np.rint(self.std * bank_rng.standard_normal(shape, dtype=np.float32))
        k, dy, dx = rng.integers(self.BANK_SIZE), rng.integers(self.MARGIN), rng.integers(self.MARGIN)
        return self._bank[k, dy : dy + height, dx : dx + width]

    def apply(self, image: np.ndarray, image_time: float) -> np.ndarray:
        """``image`` (H, W, 3 or 4) uint8 with the noise of the frame taken at ``image_time`` [s], saturated
        at 0 and 255; a new array."""
        if self.std <= 0 or image.size == 0:
            return np.array(image)
        rng = np.random.default_rng([self.seed, int(round(image_time * 1e6))])
        noise = self._noise(image.shape[0], image.shape[1], rng)[..., : image.shape[2]]
        return cv2.add(image, np.ascontiguousarray(noise), dtype=cv2.CV_8U)
