"""The paper's second step (section 3.4): inside the detector's box, a precise tracking point found by image
processing. For a NEMA 1-15 receptacle it is the midpoint of its two slots, the origin of the receptacle
frame R (``ckm_drake.socket_plug``), and the slots' line gives the receptacle's roll in the image.

A YOLO box centre is a few pixels off (a box is loose, and a plugged receptacle's box is cut by the plug);
at 0.3 m a pixel is half a millimetre, and the slots leave about a millimetre of clearance. The slots are
the two darkest elongated blobs of about the same size, side by side, inside the box: found by a threshold
relative to the box's own brightness, connected components and a pairing test.
"""

import dataclasses

import cv2
import numpy as np


@dataclasses.dataclass(frozen=True)
class SlotPair:
    """The two slots of a receptacle in the image [px]."""

    left: np.ndarray
    right: np.ndarray
    """Centroids of the slot blobs, left then right in the image."""

    @property
    def point(self) -> np.ndarray:
        """The tracking point: the midpoint of the slots [px]."""
        return (self.left + self.right) / 2

    @property
    def spacing(self) -> float:
        """The slots' distance [px] (12.7 mm on the receptacle: a range cue)."""
        return float(np.linalg.norm(self.right - self.left))

    @property
    def angle(self) -> float:
        """The slots' line against the image's x axis [rad]."""
        d = self.right - self.left
        return float(np.arctan2(d[1], d[0]))


def find_slots(rgb: np.ndarray, box, margin: float = 0.1) -> SlotPair | None:
    """The slot pair inside ``box`` (x0, y0, x1, y1 [px], grown by ``margin`` of its size), or None when
    no pair of dark, elongated, like-sized blobs side by side is there (a plug in the socket hides them)."""
    h, w = rgb.shape[:2]
    x0, y0, x1, y1 = np.asarray(box, float)
    mx, my = margin * (x1 - x0), margin * (y1 - y0)
    x0, y0 = int(max(0, np.floor(x0 - mx))), int(max(0, np.floor(y0 - my)))
    x1, y1 = int(min(w, np.ceil(x1 + mx))), int(min(h, np.ceil(y1 + my)))
    if x1 - x0 < 8 or y1 - y0 < 8:
        return None
    gray = cv2.cvtColor(np.ascontiguousarray(rgb[y0:y1, x0:x1, :3]), cv2.COLOR_RGB2GRAY).astype(np.float32)
    gray = cv2.GaussianBlur(gray, (3, 3), 0)
    face = float(np.percentile(gray, 60))  # the receptacle's face dominates its box
    dark = float(np.percentile(gray, 0.3))  # the slots are 1-3 % of the box
    if face - dark < 25:  # no contrast: a dark faceplate, or nothing to find
        return None
    mask = (gray < (face + dark) / 2).astype(np.uint8)
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    area_box = mask.size
    blobs = []
    for k in range(1, count):
        x, y, bw, bh, area = stats[k]
        if area < 4 or area > 0.08 * area_box:
            continue
        if x == 0 or y == 0 or x + bw == mask.shape[1] or y + bh == mask.shape[0]:
            continue  # touches the crop's edge: a shadow or the plate's border, not a slot
        ys, xs = np.nonzero(labels == k)
        eig, vec = np.linalg.eigh(np.cov(np.stack([xs, ys])))
        elongation = np.sqrt(eig[1] / max(eig[0], 1e-6))
        if elongation < 1.8:
            continue  # slots are about four times as long as wide
        blobs.append((centroids[k] + [x0, y0], float(area), float(np.sqrt(eig[1])), vec[:, 1]))
    best, best_score = None, np.inf
    for i in range(len(blobs)):
        for j in range(i + 1, len(blobs)):
            (ci, ai, li, ui), (cj, aj, lj, uj) = blobs[i], blobs[j]
            d = np.linalg.norm(ci - cj)
            length = (li + lj) / 2  # one standard deviation along a slot: about 0.29 x its length
            ratio = d / max(length, 1e-6)  # NEMA 1-15: 12.7 mm apart, slots ~7-9 mm long (ratio ~5)
            if not 2.5 < ratio < 9.0 or max(ai, aj) > 2.5 * min(ai, aj):
                continue
            parallel = abs(float(ui @ uj))  # the slots are parallel ...
            across = abs(float(ui @ (cj - ci))) / max(d, 1e-6)  # ... and side by side, not end to end
            if parallel < 0.9 or across > 0.5:
                continue
            score = abs(np.log(ratio / 5.0)) + abs(np.log(ai / aj)) + across
            if score < best_score:
                best, best_score = (ci, cj), score
    if best is None:
        return None
    a, b = sorted(best, key=lambda c: c[0])
    return SlotPair(np.asarray(a, float), np.asarray(b, float))
