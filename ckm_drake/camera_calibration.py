"""A camera's intrinsics and distortion from views of a ChArUco board or a chessboard (OpenCV's ``cv2.aruco``
and ``calibrateCamera``), with the checks that make a calibration trustworthy: enough views with enough
corners, views that are not all alike, and each view's reprojection error.

Pixel coordinates follow OpenCV: the centre of pixel (row i, column j) is at (x, y) = (j, i).
"""

import dataclasses

import cv2
import numpy as np

KINDS = ("charuco", "chessboard")
MIN_TILT_SPREAD_DEG = 10.0
"""The views' board normals must spread at least this much: views of one attitude leave the focal length
and the board's distance confounded."""


class CalibrationError(ValueError):
    """Views that cannot give a calibration; the text is one line saying what to do."""


@dataclasses.dataclass(frozen=True)
class Board:
    """A planar calibration target: ``columns`` x ``rows`` squares of ``square`` [m]; a ChArUco board also
    has ArUco markers of ``marker`` [m] from ``dictionary`` in its white squares."""

    kind: str = "charuco"
    columns: int = 9
    rows: int = 6
    square: float = 0.03
    marker: float = 0.022
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"board kind {self.kind!r}; allowed: {', '.join(KINDS)}")
        if not (3 <= self.columns <= 40 and 3 <= self.rows <= 40):
            raise ValueError(f"board {self.columns} x {self.rows} squares; allowed: 3 to 40 each way")
        if not 0.001 <= self.square <= 1.0:
            raise ValueError(f"board square {self.square} m; allowed: 0.001 to 1 m")
        if self.kind == "charuco" and not 0 < self.marker < self.square:
            raise ValueError(f"board marker {self.marker} m; allowed: above 0 and below the square")
        if self.kind == "charuco" and not hasattr(cv2.aruco, self.dictionary):
            raise ValueError(f"board dictionary {self.dictionary!r}; allowed: OpenCV's, such as DICT_5X5_100")

    def charuco(self):
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.columns, self.rows), self.square, self.marker, dictionary)

    @property
    def size_m(self) -> tuple[float, float]:
        return self.columns * self.square, self.rows * self.square

    def image(self, pixels_per_square: int = 120, margin_squares: float = 0.5) -> np.ndarray:
        """The board to print, grey uint8, with a white margin: square k's left edge is at pixel column
        ``margin + k * pixels_per_square`` (so 1 m of board is ``pixels_per_square / square`` pixels)."""
        margin = int(round(margin_squares * pixels_per_square))
        w, h = self.columns * pixels_per_square, self.rows * pixels_per_square
        if self.kind == "charuco":
            inner = self.charuco().generateImage((w, h), marginSize=0, borderBits=1)
        else:
            rows, cols = np.indices((h, w)) // pixels_per_square
            inner = np.where((rows + cols) % 2 == 0, 0, 255).astype(np.uint8)
        return cv2.copyMakeBorder(inner, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255)

    def detect(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(image points (N, 2) [px], object points (N, 3) [m] on the board's plane z = 0) of the corners
        found in ``image`` (grey, or RGB), or None."""
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        if self.kind == "charuco":
            corners, ids, _, _ = cv2.aruco.CharucoDetector(self.charuco()).detectBoard(grey)
            if ids is None or len(ids) < 6:
                return None
            obj, img = self.charuco().matchImagePoints(corners, ids)
            return img.reshape(-1, 2).astype(np.float64), obj.reshape(-1, 3).astype(np.float64)
        pattern = (self.columns - 1, self.rows - 1)
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        found, corners = cv2.findChessboardCorners(grey, pattern, flags=flags)
        if not found:
            return None
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
        corners = cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1), criteria)
        grid = np.indices(pattern).T.reshape(-1, 2) + 1  # inner corners, row by row
        obj = np.hstack([grid * self.square, np.zeros((len(grid), 1))])
        return corners.reshape(-1, 2).astype(np.float64), obj


@dataclasses.dataclass
class Calibration:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: list[float]
    """OpenCV's (k1, k2, p1, p2, k3)."""
    rms_reprojection_px: float
    views: list[dict]
    """Per view: its name, the corners found, ``used`` (False: too few) and its reprojection RMS [px]."""
    tilt_spread_deg: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def calibrate(views, board: Board, *, min_views: int = 10, min_corners: int = 8) -> Calibration:
    """Calibrates from ``views``: (name, image) pairs (grey or RGB uint8, all of one size). Raises
    :class:`CalibrationError` where too few views show the board, or the views are all alike."""
    size, image_points, object_points, report = None, [], [], []
    for name, image in views:
        if size is None:
            size = image.shape[1::-1]
        elif image.shape[1::-1] != size:
            raise CalibrationError(
                f"view {name}: {image.shape[1]} x {image.shape[0]} px; the first was {size[0]} x {size[1]} px"
            )
        found = board.detect(image)
        if found is None or len(found[0]) < min_corners:
            report.append({"name": name, "corners": 0 if found is None else len(found[0]), "used": False})
            continue
        image_points.append(found[0].astype(np.float32))
        object_points.append(found[1].astype(np.float32))
        report.append({"name": name, "corners": len(found[0]), "used": True})
    if len(image_points) < min_views:
        raise CalibrationError(
            f"the board ({board.kind}, {board.columns} x {board.rows}) was found in {len(image_points)} of "
            f"{len(report)} views; at least {min_views} needed: take more views, the whole board in each"
        )
    # k3 held at 0: with it free the principal point wanders (1.3 px standard deviation, 25 views)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        object_points, image_points, size, None, None, flags=cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    )
    normals = np.array([cv2.Rodrigues(r)[0][:, 2] for r in rvecs])
    spread = float(np.degrees(np.arccos(np.clip(normals @ normals.T, -1.0, 1.0))).max())
    if spread < MIN_TILT_SPREAD_DEG:
        raise CalibrationError(
            f"the views' board attitudes differ by {spread:.1f} degrees at most; at least "
            f"{MIN_TILT_SPREAD_DEG:g} needed: tilt the board 20 to 40 degrees one way and the other"
        )
    used = iter(zip(object_points, image_points, rvecs, tvecs, strict=True))
    for view in report:
        if view["used"]:
            obj, img, r, t = next(used)
            projected, _ = cv2.projectPoints(obj, r, t, K, dist)
            view["rms_px"] = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - img) ** 2, axis=1))))
    return Calibration(
        width=int(size[0]), height=int(size[1]), fx=float(K[0, 0]), fy=float(K[1, 1]), cx=float(K[0, 2]),
        cy=float(K[1, 2]), distortion=[float(v) for v in dist.reshape(-1)[:5]],
        rms_reprojection_px=float(rms), views=report, tilt_spread_deg=spread,
    )  # fmt: skip


def project_board(board: Board, K: np.ndarray, R: np.ndarray, t: np.ndarray, size, *, pixels_per_square=120):
    """The board's image seen by a pinhole camera ``K`` (no distortion) with the board's frame at (R, t) in
    the camera's (z = 0 its plane, x along its columns, y along its rows, from the first square's corner),
    on a mid-grey background: a check of :func:`calibrate` with a camera of known intrinsics."""
    picture = board.image(pixels_per_square)
    margin = (picture.shape[1] - board.columns * pixels_per_square) / 2
    per_metre = pixels_per_square / board.square
    # board picture pixel (u, v), OpenCV-centred, is at board point (u + 0.5 - margin, v + 0.5 - margin)
    # / per_metre; then the camera: K [r1 r2 t]
    offset = (0.5 - margin) / per_metre
    S = np.array([[1 / per_metre, 0, offset], [0, 1 / per_metre, offset], [0, 0, 1]])
    # rendered at twice the size and averaged down (anti-aliased): pixel centres x2 = 2 x + 0.5
    K2 = np.array([[2, 0, 0.5], [0, 2, 0.5], [0, 0, 1]]) @ K
    H = K2 @ np.column_stack([R[:, 0], R[:, 1], t]) @ S
    big = cv2.warpPerspective(picture, H, (2 * size[0], 2 * size[1]), flags=cv2.INTER_LINEAR, borderValue=128)
    return cv2.resize(big, tuple(size), interpolation=cv2.INTER_AREA)
