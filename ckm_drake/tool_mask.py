"""Where the camera sees the robot's own tool (plug-in's plug in the jaws, which rides with the camera).

The nominal silhouette is projected from the plug's nominal grip; the real grip is off by up to a millimetre
and two degrees (the scenario's grasp jitter), which moves the blades' tips 10-20 px in the image at the
stroke's range (probed, plug-in seed 12: a blade tip 16 px out of the nominal silhouette joined the slot
next to it, and the slots were lost 39 mm before home). The tool is a few centimetres from the camera,
nearer than the depth stream's minimum range, so it is what has no depth next to the nominal silhouette.
"""

import cv2
import numpy as np


def distance_to(mask: np.ndarray) -> np.ndarray:
    """Each pixel's distance to ``mask`` [px] (0 on it)."""
    return cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 5)


def tool_silhouette(nominal: np.ndarray, depth: np.ndarray | None, band_px: float = 24.0,
                    grow_px: int = 2, clear: np.ndarray | None = None) -> np.ndarray | None:  # fmt: skip
    """The ``nominal`` silhouette (H x W bool) with the pixels that have no depth (0 in ``depth``, [m]) and
    are connected to it within ``band_px`` of it, grown by ``grow_px`` (the depth stream's coarser pixels);
    None when the depth cannot tell: another shape, or less than half of the band's outer edge (its last
    3 px) in range (a wall too near, or nothing there). ``clear``: ``distance_to(nominal)``, if at hand."""
    if depth is None or depth.shape != nominal.shape or not nominal.any():
        return None
    clear = distance_to(nominal) if clear is None else clear
    band = (clear > 0) & (clear < band_px)
    unseen = band & ~(depth > 0)
    edge = band & (clear >= band_px - 3)
    if not edge.any() or (edge & unseen).sum() > edge.sum() / 2:
        return None
    near = (nominal | unseen).astype(np.uint8)
    _, labels = cv2.connectedComponents(near, connectivity=8)
    touching = np.unique(labels[nominal])
    tool = np.isin(labels, touching[touching > 0])
    return cv2.dilate(tool.astype(np.uint8), np.ones((2 * grow_px + 1,) * 2, np.uint8)).astype(bool)
