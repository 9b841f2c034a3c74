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

from ckm_drake.socket_plug import BLADE_SPACING, HOT_BLADE_WIDTH, NEUTRAL_BLADE_WIDTH

HALF_LENGTH = ((HOT_BLADE_WIDTH + NEUTRAL_BLADE_WIDTH) / 2 + 2 * 0.35e-3) / 2 / BLADE_SPACING
"""Half a slot's length over the slots' spacing: the blades' mean width and 0.35 mm of clearance a side."""


@dataclasses.dataclass(frozen=True)
class SlotPair:
    """The two slots of a receptacle in the image [px]."""

    left: np.ndarray
    right: np.ndarray
    """Centroids of the slot blobs, left then right in the image."""
    axis: np.ndarray | None = None
    """The slots' long axis in the image (a unit vector)."""
    cut: bool = False
    """Whether a slot was cut by the tool's own silhouette and re-centred from its free end."""
    half_length: float = np.nan
    """Whole slots seen with a tool's silhouette in the image: how far each slot's centroid is from its end
    away from the tool, over the spacing (the two slots' mean); the ratio to measure a cut slot with."""

    @property
    def point(self) -> np.ndarray:
        """The tracking point: the midpoint of the slots [px]."""
        return (self.left + self.right) / 2

    @property
    def spacing(self) -> float:
        """The slots' distance across them [px] (12.7 mm on the receptacle: a range cue); along them, a
        slot's centroid is pulled by whatever hides part of it."""
        d, u = self.right - self.left, self.axis
        return float(np.linalg.norm(d) if u is None else abs(d[0] * u[1] - d[1] * u[0]))

    @property
    def angle(self) -> float:
        """The slots' line against the image's x axis [rad]."""
        d = self.right - self.left
        return float(np.arctan2(d[1], d[0]))


def _unit(v) -> np.ndarray:
    return np.asarray(v, float) / max(float(np.linalg.norm(v)), 1e-9)


def find_slots(rgb: np.ndarray, box, margin: float = 0.1, clear: np.ndarray | None = None,
               cut_px: float = 2.5, half_length: float = HALF_LENGTH) -> SlotPair | None:  # fmt: skip
    """The slot pair inside ``box`` (x0, y0, x1, y1 [px], grown by ``margin`` of its size), or None when
    no pair of dark, elongated, like-sized blobs side by side is there (a plug in the socket hides them).

    ``clear``: each pixel's distance to the silhouette of the robot's own tool (the plug in the jaws),
    painted over in ``rgb``. A slot that ends within ``cut_px`` of it is partly hidden: its centre is
    taken ``half_length`` x the spacing from its free end (by default half a NEMA 1-15 slot's mean length;
    better, the ratio measured on whole slots in earlier frames, ``SlotPair.half_length``: a slot's dark
    blob ends short of its edge where the camera sees into it), and the pair is ``cut``. Both slots cut
    on the same side, the midpoint's error from the blades' different widths cancels."""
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
        points = np.stack([xs + x0, ys + y0], 1).astype(float)
        at_tool = clear is not None and float(clear[ys + y0, xs + x0].min()) < cut_px
        eig, vec = np.linalg.eigh(np.cov(points.T))
        if not at_tool and np.sqrt(eig[1] / max(eig[0], 1e-6)) < 1.8:
            continue  # slots are about four times as long as wide (one cut by the tool can be square)
        blobs.append(dict(centre=centroids[k] + [x0, y0], area=float(area), length=float(np.sqrt(eig[1])),
                          u=vec[:, 1], points=points, at_tool=at_tool))  # fmt: skip
    best, best_score = None, np.inf
    for i in range(len(blobs)):
        for j in range(i + 1, len(blobs)):
            bi, bj = blobs[i], blobs[j]
            if bi["at_tool"] or bj["at_tool"]:
                pair = _cut_pair(bi, bj, clear, cut_px, half_length)
                if pair is not None and pair[1] < best_score:
                    best, best_score = pair
                continue
            ci, cj, ui = bi["centre"], bj["centre"], bi["u"]
            d = np.linalg.norm(ci - cj)
            length = (bi["length"] + bj["length"]) / 2  # one standard deviation along a slot: ~0.29 x it
            ratio = d / max(length, 1e-6)  # NEMA 1-15: 12.7 mm apart, slots ~7-9 mm long (ratio ~5)
            if not 2.5 < ratio < 9.0 or max(bi["area"], bj["area"]) > 2.5 * min(bi["area"], bj["area"]):
                continue
            parallel = abs(float(ui @ bj["u"]))  # the slots are parallel ...
            across = abs(float(ui @ (cj - ci))) / max(d, 1e-6)  # ... and side by side, not end to end
            if parallel < 0.9 or across > 0.5:
                continue
            score = abs(np.log(ratio / 5.0)) + abs(np.log(bi["area"] / bj["area"])) + across
            if score < best_score:
                a, b = sorted((ci, cj), key=lambda c: c[0])
                axis = _unit(ui + bj["u"] * np.sign(ui @ bj["u"]))
                pair = SlotPair(np.asarray(a, float), np.asarray(b, float), axis=axis)
                if clear is not None:
                    pair = dataclasses.replace(pair, half_length=_half_length((bi, bj), pair, clear))
                best, best_score = pair, score
    return best


def _half_length(blobs, pair: SlotPair, clear: np.ndarray) -> float:
    """The whole slots' centroid-to-far-end distance (the end away from the tool) over their spacing."""
    d = pair.right - pair.left
    u = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-9)
    ratios = []
    for blob in blobs:
        ends, room = _ends(blob, u, clear)
        ratios.append(float(np.linalg.norm(ends[int(np.argmax(room))] - blob["centre"])))
    return float(np.mean(ratios) / pair.spacing)


def _ends(blob: dict, u: np.ndarray, clear: np.ndarray):
    """A blob's two ends along ``u`` [px] and each one's distance to the tool's silhouette [px]."""
    h, w = clear.shape
    along = (blob["points"] - blob["centre"]) @ u
    ends = blob["centre"] + np.outer([along.min() - 0.5, along.max() + 0.5], u)
    room = [float(clear[int(np.clip(round(y), 0, h - 1)), int(np.clip(round(x), 0, w - 1))]) for x, y in ends]
    return ends, room


def _cut_pair(bi: dict, bj: dict, clear: np.ndarray, cut_px: float, half_length: float):
    """(the SlotPair, its score) of two blobs of which one or both end at the tool's silhouette, or None.
    The slots' long axis is square to the line between them; a blob at the tool is measured from its free
    end along it; each blob must be about a slot's thickness across (2.2 mm of 12.7 mm)."""
    d = bj["centre"] - bi["centre"]
    spacing = float(np.linalg.norm(d))
    u = np.array([-d[1], d[0]]) / max(spacing, 1e-9)
    if max(bi["area"], bj["area"]) > 5.0 * min(bi["area"], bj["area"]):
        return None
    centres, free_sides = [], []
    for blob in (bi, bj):
        across = np.ptp(blob["points"] @ (d / spacing)) + 1.0
        if not 0.09 < across / spacing < 0.3:
            return None
        if not blob["at_tool"]:
            centres.append(blob["centre"])
            continue
        ends, room = _ends(blob, u, clear)
        if max(room) < cut_px:
            return None  # hidden at both ends: nothing to measure from
        if min(room) >= cut_px:  # touching it only from the side: both ends seen, the slot is whole
            centres.append(blob["centre"])
            continue
        side = int(np.argmax(room))
        free_sides.append(side)
        half = half_length * spacing
        centres.append(ends[side] - (1 if side else -1) * u * half)
    if len(set(free_sides)) > 1:
        return None  # the tool hides both slots from the same side
    a, b = sorted(centres, key=lambda c: c[0])
    score = abs(np.log(bi["area"] / bj["area"]))
    return SlotPair(np.asarray(a, float), np.asarray(b, float), axis=u, cut=bool(free_sides)), score
