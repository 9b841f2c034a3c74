"""Sub-pixel detection of a red laser dot in an RGB image.

A pixel's *redness* is R - max(G, B): high on a red laser spot, near zero on white glare (R = G = B)
and on grey or blue backgrounds. The spot is the connected region of redness above a threshold with the
largest summed redness; its centre is the redness-weighted centroid (first image moments) of that region,
which is sub-pixel. Pixel (row i, column j) has its centre at (x, y) = (j, i), OpenCV's convention.
"""

import dataclasses

import cv2
import numpy as np


@dataclasses.dataclass
class LaserDotConfig:
    threshold: float = 60.0
    """Least redness R - max(G, B) of a spot pixel [0-255]."""
    min_area: int = 3
    """Fewest pixels of a spot."""
    max_area: int = 5000
    """Most pixels of a spot (larger red regions are not a laser dot)."""
    ambiguity_ratio: float = 0.5
    """A second spot with at least this fraction of the best one's summed redness makes the detection
    ambiguous (two dots, or a reflection): it is reported with low confidence and not valid."""


@dataclasses.dataclass(frozen=True)
class LaserDot:
    center: np.ndarray  # (x, y) [px]
    valid: bool
    confidence: float  # in [0, 1]
    num_spots: int


NO_DOT = LaserDot(np.array([np.nan, np.nan]), False, 0.0, 0)


def detect_laser_dot(rgb: np.ndarray, config: LaserDotConfig | None = None) -> LaserDot:
    """Finds the laser dot in an (H, W, 3 or 4) uint8 RGB(A) image."""
    config = config or LaserDotConfig()
    image = np.asarray(rgb)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"expected an RGB or RGBA image (H, W, 3|4); got shape {image.shape}")
    image = image[:, :, :3].astype(np.int16)
    redness = image[:, :, 0] - np.maximum(image[:, :, 1], image[:, :, 2])
    mask = (redness >= config.threshold).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    candidates = []
    for k in range(1, count):
        area = stats[k, cv2.CC_STAT_AREA]
        if not config.min_area <= area <= config.max_area:
            continue
        x0, y0 = stats[k, cv2.CC_STAT_LEFT], stats[k, cv2.CC_STAT_TOP]
        w, h = stats[k, cv2.CC_STAT_WIDTH], stats[k, cv2.CC_STAT_HEIGHT]
        sub = labels[y0 : y0 + h, x0 : x0 + w] == k
        # Weights: redness above the threshold's lower edge, so that the rim counts little.
        weights = np.where(sub, redness[y0 : y0 + h, x0 : x0 + w] - config.threshold + 1.0, 0.0)
        total = weights.sum()
        ys, xs = np.mgrid[y0 : y0 + h, x0 : x0 + w]
        center = np.array([(weights * xs).sum() / total, (weights * ys).sum() / total])
        candidates.append((float(total), center, float(redness[y0 : y0 + h, x0 : x0 + w][sub].max())))
    if not candidates:
        return NO_DOT
    candidates.sort(key=lambda c: -c[0])
    best_total, center, peak = candidates[0]
    strength = min(1.0, (peak - config.threshold + 1.0) / (255.0 - config.threshold + 1.0) * 2.0)
    if len(candidates) > 1:
        ratio = candidates[1][0] / best_total
        if ratio >= config.ambiguity_ratio:
            return LaserDot(center, False, float(strength * (1.0 - ratio)), len(candidates))
        strength *= 1.0 - ratio
    return LaserDot(center, True, float(strength), len(candidates))
