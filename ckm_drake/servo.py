"""Image-based visual servoing math (paper eq. 25-34), no Drake systems.

Pixel coordinates (u, v) are measured from the principal point (c_x, c_y), v pointing down the image;
twists are ordered [v; omega] (paper's convention) and expressed in the camera frame C unless named
otherwise. The structure follows ViSP: features, interaction matrices and the control law are separate,
and the interaction-matrix choice and the gain are options.
"""

import dataclasses
import enum

import numpy as np


class ServoError(ValueError):
    """A servo task that cannot be computed (a point behind the camera, no free dof, ...)."""


@dataclasses.dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics [px]. Defaults: a RealSense D435i colour stream at 640 x 480.

    Pixel coordinates follow OpenCV: the centre of pixel (row i, column j) is at (x, y) = (j, i), so the
    image centre of a 640 x 480 image is (319.5, 239.5).
    """

    width: int = 640
    height: int = 480
    fx: float = 615.0
    fy: float = 615.0
    cx: float = 319.5
    cy: float = 239.5

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"CameraIntrinsics.{name} = {value}; allowed: > 0 px")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"CameraIntrinsics size {self.width} x {self.height}; allowed: positive")

    def centred(self, pixels) -> np.ndarray:
        """Image pixels (..., 2) to coordinates from the principal point."""
        return np.asarray(pixels, float) - np.array([self.cx, self.cy])

    def project(self, p_CP) -> np.ndarray:
        """Pixels (..., 2) of points p_CP (..., 3) [m] in the camera frame (z forward); eq. 25 and 29."""
        p = np.asarray(p_CP, float)
        if np.any(p[..., 2] <= 0):
            raise ServoError(f"point behind the camera: depth {np.min(p[..., 2])} m; allowed: > 0")
        return np.stack(
            [self.fx * p[..., 0] / p[..., 2] + self.cx, self.fy * p[..., 1] / p[..., 2] + self.cy], -1
        )


def interaction_matrix(intrinsics: CameraIntrinsics, pixels, depths) -> np.ndarray:
    """Paper eq. 30 (with the reading notes' fx != fy terms): d(u, v)/dt = L V_C, stacked (2N, 6).

    For a point at (u, v) from the principal point with depth Z:
    L_u = [-fx/Z, 0, u/Z, u v/fy, -(fx^2 + u^2)/fx, (fx/fy) v],
    L_v = [0, -fy/Z, v/Z, (fy^2 + v^2)/fy, -u v/fx, -(fy/fx) u].
    """
    uv = intrinsics.centred(np.reshape(pixels, (-1, 2)))
    Z = np.broadcast_to(np.asarray(depths, float).reshape(-1), (len(uv),))
    bad = np.flatnonzero(~(Z > 0))
    if len(bad):
        raise ServoError(f"depth Z = {Z[bad[0]]} of point {bad[0]}; allowed: > 0 m (in front of the camera)")
    fx, fy = intrinsics.fx, intrinsics.fy
    u, v = uv[:, 0], uv[:, 1]
    zero = np.zeros_like(u)
    Lu = np.stack([-fx / Z, zero, u / Z, u * v / fy, -(fx * fx + u * u) / fx, fx / fy * v], -1)
    Lv = np.stack([zero, -fy / Z, v / Z, (fy * fy + v * v) / fy, -u * v / fx, -fy / fx * u], -1)
    return np.stack([Lu, Lv], 1).reshape(-1, 6)


class InteractionChoice(enum.Enum):
    CURRENT = "current"  # L at the current features and depths
    DESIRED = "desired"  # L at the desired features and depths (constant for a fixed goal)
    MEAN = "mean"  # (L_current + L_desired) / 2


@dataclasses.dataclass
class Gain:
    """Constant (lambda_inf == lambda_0) or adaptive gain [1/s], ViSP's form:
    lambda(x) = (l0 - linf) exp(-l0_slope x / (l0 - linf)) + linf, x = ||e||_inf [px]."""

    at_zero: float = 2.0
    """lambda_0: gain at zero error."""
    at_infinity: float = 2.0
    """lambda_inf: gain for large errors."""
    slope_at_zero: float = 0.0
    """lambda_0': slope of lambda at zero error [1/(s px)]."""

    def __call__(self, error_inf_norm: float) -> float:
        l0, linf = self.at_zero, self.at_infinity
        if l0 == linf or self.slope_at_zero == 0:
            return l0
        return (l0 - linf) * np.exp(-self.slope_at_zero * error_inf_norm / (l0 - linf)) + linf


@dataclasses.dataclass
class IbvsLaw:
    """V_C = L^+ (-lambda e + ds*/dt) for the camera dof the robot can produce (``dof_mask``)."""

    intrinsics: CameraIntrinsics = dataclasses.field(default_factory=CameraIntrinsics)
    choice: InteractionChoice = InteractionChoice.CURRENT
    gain: Gain = dataclasses.field(default_factory=Gain)
    dof_mask: tuple = (True, True, True, True, True, True)
    """Which of [vx, vy, vz, wx, wy, wz] the camera may use; the others are held at zero."""

    def __post_init__(self) -> None:
        if len(self.dof_mask) != 6:
            raise ValueError(f"dof_mask must have 6 entries; got {len(self.dof_mask)}")
        if not any(self.dof_mask):
            raise ServoError("dof_mask frees no camera dof: the task has nothing to move")

    def twist(self, features, desired, depths, desired_depths=None, desired_rates=None) -> np.ndarray:
        """The camera twist [v; omega] in C [m/s, rad/s]."""
        s = np.reshape(features, (-1, 2))
        s_star = np.reshape(desired, (-1, 2))
        if s.shape != s_star.shape:
            raise ValueError(f"{len(s)} features but {len(s_star)} desired features")
        e = (s - s_star).reshape(-1)
        if self.choice is InteractionChoice.CURRENT:
            L = interaction_matrix(self.intrinsics, s, depths)
        else:
            Z_star = depths if desired_depths is None else desired_depths
            L_star = interaction_matrix(self.intrinsics, s_star, Z_star)
            L = (
                L_star
                if self.choice is InteractionChoice.DESIRED
                else 0.5 * (L_star + interaction_matrix(self.intrinsics, s, depths))
            )
        mask = np.asarray(self.dof_mask, bool)
        rhs = -self.gain(float(np.max(np.abs(e)))) * e
        if desired_rates is not None:
            rhs = rhs + np.reshape(desired_rates, -1)
        V = np.zeros(6)
        V[mask] = np.linalg.pinv(L[:, mask]) @ rhs
        return V


def camera_twist_in_base(V_C, X_WC, reference: str = "camera") -> np.ndarray:
    """Carries a camera twist [v; omega] in C to the robot base W (paper eq. 32-34).

    ``reference="camera"``: the velocity of the camera's origin, [R v; R omega] (what a tool Jacobian at
    the camera frame takes). ``reference="base_origin"``: eq. 34, [[R, [r]x R], [0, R]] V_C, the spatial
    twist at W's origin, with R, r the rotation and position of C in W.
    """
    V_C = np.asarray(V_C, float)
    X = np.asarray(X_WC, float)
    R, r = X[:3, :3], X[:3, 3]
    v, w = R @ V_C[:3], R @ V_C[3:]
    if reference == "camera":
        return np.concatenate([v, w])
    if reference == "base_origin":
        return np.concatenate([v + np.cross(r, w), w])
    raise ValueError(f"reference = {reference!r}; allowed: 'camera', 'base_origin'")


@dataclasses.dataclass
class ImageToRobotMap:
    """Paper eq. 31: [x; y]_robot = R [u; v] + T, a planar (affine) map from pixels to metres."""

    R: np.ndarray
    T: np.ndarray
    residual_rms: float = 0.0
    """RMS of the calibration residuals [m]."""

    def __call__(self, pixels) -> np.ndarray:
        return np.asarray(pixels, float) @ np.asarray(self.R).T + np.asarray(self.T)

    def velocity(self, pixel_rates) -> np.ndarray:
        """Robot-plane velocity [m/s] of a pixel velocity [px/s]."""
        return np.asarray(pixel_rates, float) @ np.asarray(self.R).T

    def pixel_velocity(self, robot_rates) -> np.ndarray:
        """Pixel velocity [px/s] of a robot-plane velocity [m/s] (the inverse of ``velocity``)."""
        return np.asarray(robot_rates, float) @ np.linalg.inv(self.R).T


def fit_image_to_robot_map(pixels, robot_xy) -> ImageToRobotMap:
    """Least-squares calibration of eq. 31 from N >= 3 non-collinear observations."""
    P = np.asarray(pixels, float).reshape(-1, 2)
    Y = np.asarray(robot_xy, float).reshape(-1, 2)
    if len(P) != len(Y):
        raise ValueError(f"{len(P)} image points but {len(Y)} robot points")
    A = np.concatenate([P, np.ones((len(P), 1))], 1)
    if len(P) < 3 or np.linalg.matrix_rank(A) < 3:
        raise ServoError(f"calibration needs 3 or more non-collinear image points; got {len(P)}")
    theta, *_ = np.linalg.lstsq(A, Y, rcond=None)
    residual = Y - A @ theta
    return ImageToRobotMap(
        theta[:2].T.copy(), theta[2].copy(), float(np.sqrt(np.mean(np.sum(residual**2, 1))))
    )


@dataclasses.dataclass(frozen=True)
class FeatureMeasurement:
    """Point features of one image: pixels (N, 2) and the time the image was taken [s]."""

    pixels: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    time: float = -np.inf
    valid: bool = False
    confidence: float = 0.0
