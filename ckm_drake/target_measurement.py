"""What the eye-in-hand servo measures of its target in one frame: the tracking point [px], its depth [m],
the receptacle's roll in the image and the wall's normal, from the YOLO box, the colour image and the
aligned depth image.

A socket's tracking point is its slots' midpoint (``ckm_drake.tracking_point``), a plug's the middle of
its back face, found in the depth image as the plane most of what stands out of the wall lies on (its
cable stub, a cylinder out of the face, lies on none, and a box centre falls on it). The depth comes from
the depth image where it has enough valid pixels; closer than the D435i's minimum range it has none, and
the size of a known feature gives it instead: the slots' 12.7 mm spacing (socket), or the plug's face
followed by its colour, its size calibrated against the depth while both were seen (else the plug's box
width). The normal is a plane found in a ring around the box (the wall plate), so it exists only beyond
the minimum range.
"""

import dataclasses

import cv2
import numpy as np

from ckm_drake.servo import CameraIntrinsics
from ckm_drake.socket_plug import BLADE_SPACING
from ckm_drake.tracking_point import HALF_LENGTH, find_slots


@dataclasses.dataclass(frozen=True)
class TargetMeasurement:
    valid: bool = False
    time: float = -np.inf
    """When the image was taken [s]."""
    pixel: np.ndarray = dataclasses.field(default_factory=lambda: np.full(2, np.nan))
    depth: float = np.nan
    """Z of the tracking point in the camera frame [m]."""
    depth_source: str = ""
    """'depth' (the depth image), 'face' (a plug's back face in it), 'colour' (that face followed by its
    colour, closer than the depth's range), 'wall' (the wall plane around a plug), 'slots' (the slots'
    spacing) or 'box' (the plug's width)."""
    roll: float = np.nan
    """The slots' line against the image's x axis [rad] (NaN when the slots are not seen, or cut)."""
    cut: bool = False
    """The slots were found partly hidden by the tool's own silhouette (``find_slots``)."""
    half_length: float = np.nan
    """The slots' half length over their spacing as measured on whole slots (``SlotPair.half_length``)."""
    normal: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))
    """The wall's unit normal in the camera frame, towards the camera (NaN without depth)."""
    box: np.ndarray = dataclasses.field(default_factory=lambda: np.full(4, np.nan))
    score: float = 0.0
    face: "FaceTrack | None" = None
    """A plug's back face as last seen (its colour, extent and size cue), to follow it by its colour."""

    @property
    def found(self) -> bool:
        """Whether image processing found the target's own features (the slots, whole or cut, or a plug's
        back face, in the depth image or by its colour), not only a box: what a track can be kept by when
        the detector misses a frame, and what the stroke servos on."""
        return self.valid and (np.isfinite(self.roll) or self.cut or self.depth_source in ("face", "colour"))


@dataclasses.dataclass(frozen=True)
class FaceTrack:
    """A plug's back face in the image: what follows it by its colour once it is nearer than the depth's
    minimum range (:func:`colour_face`)."""

    rgb: np.ndarray
    """The face's colour: the median of the pixels on its plane in the depth image."""
    extent: np.ndarray
    """[u0, v0, u1, v1]: its edges [px] (:func:`colour_extent`)."""
    scale: float
    """Z times the extent's height [m px], from the frames with both (its height is the plug's, so Z goes
    as one over it); a running mean."""
    aspect: float
    """The extent's width over its height, seen whole."""
    tolerance: float
    """How far from ``rgb`` its pixels may be (8-bit levels, each channel): 3 + 4 robust standard deviations
    of its pixels' colour (the camera's noise), 6 to 20."""
    time: float
    """When it was last seen [s]."""


def _grow(box, factor: float, width: int, height: int) -> tuple[int, int, int, int]:
    x0, y0, x1, y1 = box
    mx, my = factor * (x1 - x0), factor * (y1 - y0)
    return (int(max(0, x0 - mx)), int(max(0, y0 - my)), int(min(width, x1 + mx)), int(min(height, y1 + my)))


def box_depth(depth: np.ndarray, box, min_pixels: int = 30) -> float:
    """Median valid depth inside the box's middle half [m], NaN with fewer than ``min_pixels``."""
    x0, y0, x1, y1 = box
    cx, cy, hw, hh = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 4, (y1 - y0) / 4
    patch = depth[int(max(0, cy - hh)) : int(cy + hh) + 1, int(max(0, cx - hw)) : int(cx + hw) + 1]
    values = patch[patch > 0]
    return float(np.median(values)) if values.size >= min_pixels else np.nan


def wall_normal(depth: np.ndarray, intrinsics: CameraIntrinsics, box, min_points: int = 200) -> np.ndarray:
    """Unit normal (towards the camera) of a plane fitted to the valid depth in a ring around ``box`` (the
    box grown by 60 %, the box itself left out), NaN with fewer than ``min_points`` (:func:`wall_plane`)."""
    return wall_plane(depth, intrinsics, box, min_points)[0]


def wall_plane(depth: np.ndarray, intrinsics: CameraIntrinsics, box, min_points: int = 200,
               inlier: float = 1.5e-3, tries: int = 60, step: int = 2):  # fmt: skip
    """(unit normal towards the camera, a point on the plane) [camera frame, m], as :func:`wall_normal`.

    The ring leaves out the box grown by 15 % (the raised receptacle's sides, seen obliquely, lie outside
    a tight box). The plane is the one most of the ring's points lie on, within ``inlier`` (a millimetre
    and a half: the depth's 1 mm steps and its noise at 0.3 m; growing with Z squared), found by RANSAC
    from ``tries`` samples and fitted to those points by least squares: a wall plate that fills only part
    of the ring, 6-7 mm proud of the wall, tilted a fit of all its points by 2-3 degrees. The ring's every
    ``step``-th pixel each way is used (up to 300,000 pixels close up: a quarter of them fit the plane as
    well), ``min_points`` counting the pixels they stand for."""
    h, w = depth.shape
    window, hole = _grow(box, 0.6, w, h), _grow(box, 0.15, w, h)
    _, _, z, points = _back_project(depth, intrinsics, window, hole=hole, step=step)
    if len(z) * step * step < min_points:
        return np.full(3, np.nan), np.full(3, np.nan)
    plane = _dominant_plane(points, _threshold(inlier, z), tries, -(-min_points // (step * step)))
    return (plane[0], plane[1]) if plane else (np.full(3, np.nan), np.full(3, np.nan))


def _back_project(depth: np.ndarray, intrinsics: CameraIntrinsics, window, hole=None, step: int = 1):
    """The pixels with a depth in a window (x0, y0, x1, y1) of the depth image, less those in ``hole`` (a
    window inside it), every ``step``-th each way from the window's corner, in the image's row order: their
    columns u and rows v [px], depths z [m] and points in the camera frame [m] (N x 3)."""
    x0, y0, x1, y1 = window
    patch = depth[y0:y1, x0:x1]
    seen = patch > 0
    if hole is not None:
        seen[hole[1] - y0 : hole[3] - y0, hole[0] - x0 : hole[2] - x0] = False
    patch, seen = patch[::step, ::step], seen[::step, ::step]
    v, u = np.nonzero(seen)
    u, v, z = u * step + x0, v * step + y0, patch[seen].astype(float)
    points = np.empty((len(z), 3))
    points[:, 0] = (u - intrinsics.cx) / intrinsics.fx * z
    points[:, 1] = (v - intrinsics.cy) / intrinsics.fy * z
    points[:, 2] = z
    return u, v, z, points


def _threshold(inlier: float, z: np.ndarray) -> float:
    """A plane's inlier distance at these depths: ``inlier`` out to 0.3 m, growing with Z squared beyond
    (the stereo noise)."""
    return inlier * max(1.0, (float(np.median(z)) / 0.3) ** 2)


def _dominant_plane(points: np.ndarray, threshold: float, tries: int, min_points: int):
    """(unit normal towards the camera, centroid, inlier mask) of the plane most ``points`` lie on within
    ``threshold`` (RANSAC on at most 2,000 of them, then least squares on all its inliers), or None."""
    rng = np.random.default_rng(0)  # the same frame gives the same plane
    scored = points[rng.choice(len(points), min(len(points), 2000), replace=False)]
    a, b, c = np.moveaxis(scored[rng.integers(0, len(scored), (tries, 3))], 1, 0)  # each (tries, 3)
    normals = np.cross(b - a, c - a)
    length = np.linalg.norm(normals, axis=1)
    ok = length >= 1e-12
    if not ok.any():
        return None
    a, normals = a[ok], normals[ok] / length[ok, None]
    counts = (np.abs(scored @ normals.T - np.sum(a * normals, axis=1)) < threshold).sum(axis=0)
    k = int(np.argmax(counts))  # the first of the best, as a loop over the tries would keep
    inliers = np.abs((points - a[k]) @ normals[k]) < threshold
    if inliers.sum() < min_points:
        return None
    chosen = points[inliers]
    centre = chosen.mean(0)
    offsets = chosen - centre
    normal = np.linalg.eigh(offsets.T @ offsets)[1][:, 0]  # least squares: the scatter's least axis
    return (-normal if normal[2] > 0 else normal), centre, inliers


def plug_face(depth: np.ndarray, intrinsics: CameraIntrinsics, box, wall_normal, wall_point,
              min_height: float = 0.015, inlier: float = 1.5e-3, min_points: int = 150,
              min_range: float = 0.0):  # fmt: skip
    """A plug's back face in the depth image, the tracking point of a plug found by image processing:
    (the centre of its extent in the image [px], Z there [m]) or None. The pixels in the box (grown by a
    fifth) more than ``min_height`` in front of the wall plane are the plug and its cable stub; the face
    is the plane most of them lie on (the stub, a cylinder, lies on none), its centre the middle of its
    pixels' extent (2nd to 98th percentile): the stub hides part of it, which would pull a centroid. None
    where a corner of it is within 3 mm of ``min_range`` (the depth's): the rest of the face, or the stub's
    root, would pass for it."""
    h, w = depth.shape
    u, v, z, points = _back_project(depth, intrinsics, _grow(box, 0.2, w, h))
    proud = (points - wall_point) @ wall_normal > min_height
    if proud.sum() < min_points:
        return None
    plane = _dominant_plane(points[proud], _threshold(inlier, z[proud]), 60, min_points)
    if plane is None:
        return None
    normal, centre, inliers = plane
    us, vs = u[proud][inliers], v[proud][inliers]
    (u0, u1), (v0, v1) = np.percentile(us, [2, 98]), np.percentile(vs, [2, 98])
    corners = [plane_depth(normal, centre, intrinsics, (a, b)) for a in (u0, u1) for b in (v0, v1)]
    if min(corners) < min_range + 3e-3:
        return None  # part of the face is nearer than the depth's range: what is left is not all of it
    pixel = np.array([(u0 + u1) / 2, (v0 + v1) / 2])
    return pixel, plane_depth(normal, centre, intrinsics, pixel), np.array([u0, v0, u1, v1]), (us, vs)


def colour_face(rgb: np.ndarray, last: FaceTrack, max_growth: float = 1.25):
    """A plug's back face found by its colour near where it was: (pixel [px], Z [m], extent) or None.

    The face is where :func:`colour_extent` finds it, its centre the tracking point (as :func:`plug_face`)
    and Z the face's ``scale`` over the extent's height. Cut by the image's left or right edge (the camera
    sits beside the jaws: close up, the plug runs out of the picture sideways), its other side is where
    the face's ``aspect`` puts it. None where its height is not between 0.95 times the last one and
    ``max_growth`` times it (the camera approaches and the face grows, a frame apart by a few per cent),
    or its scale is unknown."""
    found = colour_extent(rgb, last.rgb, last.extent, last.tolerance)
    if found is None or not np.isfinite(last.scale):
        return None
    extent, side = found
    height, last_height = extent[3] - extent[1], last.extent[3] - last.extent[1]
    if not 0.95 * last_height <= height <= max_growth * last_height:
        return None
    if side == "left":
        extent[0] = extent[2] - last.aspect * height
    elif side == "right":
        extent[2] = extent[0] + last.aspect * height
    return (extent[:2] + extent[2:]) / 2, last.scale / height, extent


def colour_extent(rgb: np.ndarray, colour, near, tolerance: float = 20.0):
    """(extent [u0, v0, u1, v1], side) of the largest connected piece of the pixels within ``tolerance``
    (8-bit levels, each channel) of ``colour`` inside ``near`` [px] grown by a third, opened by a 3 x 3
    square (a pixel of a near colour beside it does not join it): its outer edges [px], and '' or the
    image's edge that cuts it, 'left' or 'right'. None where the piece touches the window's edge (it runs
    on into a like colour), the image's top or bottom, or both its sides. For a plug's face: its cable
    stub, its sides (shaded) and the plate around it differ in colour or shade."""
    h, w = rgb.shape[:2]
    x0, y0, x1, y1 = _grow(near, 1 / 3, w, h)
    if x1 - x0 < 4 or y1 - y0 < 4:
        return None
    # each channel within the tolerance of the colour's whole levels: |p - c| <= t, p between c -/+ floor(t)
    level, reach = np.asarray(colour, np.int16).astype(int), int(np.floor(tolerance))
    patch = np.ascontiguousarray(rgb[y0:y1, x0:x1, :3])
    low, high = (tuple(int(c) for c in np.clip(level + d, 0, 255)) for d in (-reach, reach))
    mask = cv2.inRange(patch, low, high)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))  # no stray pixel joins it
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    bx, by, bw, bh = stats[k, :4]
    left, right = x0 + bx == 0, x0 + bx + bw == w
    window = (bx == 0 and not left) or (bx + bw == x1 - x0 and not right) or by == 0 or by + bh == y1 - y0
    if window or (left and right):
        return None
    extent = np.array([x0 + bx, y0 + by, x0 + bx + bw, y0 + by + bh], float) - [0.5, 0.5, 0.5, 0.5]
    return extent, ("left" if left else "right" if right else "")


def plane_depth(normal, point, intrinsics: CameraIntrinsics, pixel) -> float:
    """Z where the pixel's ray meets the plane (normal, point) [m]."""
    ray = np.array(
        [(pixel[0] - intrinsics.cx) / intrinsics.fx, (pixel[1] - intrinsics.cy) / intrinsics.fy, 1.0]
    )
    return float((normal @ point) / (normal @ ray))


def measure_target(rgb, depth, intrinsics: CameraIntrinsics, detection, time: float, target: str,
                   plug_width: float, plug_proud: float = 0.03, clear=None, half_length: float = np.nan,
                   min_range: float = 0.0, face: FaceTrack | None = None) -> TargetMeasurement:  # fmt: skip
    """The measurement for one frame, from the best detection of the target's class (or None).

    A socket: the slots' midpoint, Z from the depth image or the slots' spacing (``clear`` and
    ``half_length``, NaN for the slots' nominal: as in ``find_slots``). A plug: its back face in the
    depth image (:func:`plug_face`, ``min_range``: the depth's); else, with the ``face`` an earlier frame
    saw, that face by its colour (:func:`colour_face`); else its box's centre ``plug_proud`` [m] in front
    of the wall plate around it; else the depth inside its box; else its width."""
    if detection is None:
        return TargetMeasurement(time=time)
    box = np.asarray(detection.box, float)
    pixel, roll, z, source, cut, seen_half = detection.center, np.nan, np.nan, "", False, np.nan
    if target == "socket":
        half = half_length if np.isfinite(half_length) else HALF_LENGTH
        slots = find_slots(rgb, box, clear=clear, half_length=half)
        if slots is not None:
            pixel, roll, cut = slots.point, (np.nan if slots.cut else slots.angle), slots.cut
            seen_half = slots.half_length
            z, source = intrinsics.fx * BLADE_SPACING / slots.spacing, "slots"
    normal, point = wall_plane(depth, intrinsics, box) if depth is not None else (np.full(3, np.nan),) * 2
    wall = np.all(np.isfinite(normal))
    seen = (
        plug_face(depth, intrinsics, box, normal, point, min_range=min_range)
        if target == "plug" and wall
        else None
    )
    followed = colour_face(rgb, face) if seen is None and face is not None else None
    if seen is not None:
        pixel, z, extent, (us, vs) = seen
        source = "face"
        pixels = rgb[vs, us, :3].astype(float)
        colour = np.median(pixels, axis=0)
        spread = 1.4826 * np.median(np.abs(pixels - colour), axis=0).max()
        tolerance = float(np.clip(3 + 4 * spread, 6, 20))
        found = colour_extent(rgb, colour, extent, tolerance)  # its size as colour_face will measure it
        by_colour = found[0] if found is not None and not found[1] else None
        scale, aspect = np.nan, np.nan
        if by_colour is not None:
            scale, extent = z * (by_colour[3] - by_colour[1]), by_colour
            aspect = (extent[2] - extent[0]) / (extent[3] - extent[1])
        if face is not None and np.isfinite(face.scale):  # running means
            scale = face.scale if not np.isfinite(scale) else 0.8 * face.scale + 0.2 * scale
            aspect = face.aspect if not np.isfinite(aspect) else 0.8 * face.aspect + 0.2 * aspect
        face = FaceTrack(colour, extent, float(scale), float(aspect), tolerance, time)
    elif followed is not None:
        pixel, z, extent = followed
        source = "colour"
        face = dataclasses.replace(face, extent=extent, time=time)
    elif target == "plug" and wall:
        z, source = plane_depth(normal, point, intrinsics, pixel) - plug_proud * abs(normal[2]), "wall"
    elif depth is not None and np.isfinite(z_depth := box_depth(depth, box)):
        z, source = z_depth, "depth"
    elif not np.isfinite(z) and target == "plug":
        z, source = intrinsics.fx * plug_width / max(box[2] - box[0], 1.0), "box"
    return TargetMeasurement(
        valid=bool(np.isfinite(z)), time=time, pixel=np.asarray(pixel, float), depth=float(z),
        depth_source=source, roll=float(roll), cut=cut, half_length=seen_half, normal=normal, box=box,
        score=float(detection.score), face=face if source in ("face", "colour") else None,
    )  # fmt: skip
