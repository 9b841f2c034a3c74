"""Identifies a robot's physical parameters from views of a fixed calibration board taken by the tip camera
at static poses (``ckm calibrate robot``).

Each view k gives the slider positions s_k and the board's corners found in the image (pixels u_kj of
board points p_j). The model predicts them through the static equilibrium of the jointed robot
(``ckm_drake/equilibrium.py``):

    X_WT(s_k; spring_rate, payload_mass, home_offsets)   the tip plate's pose,
    X_CB = (X_WT X_TC)^-1 X_WB,   u_kj = pi(K, X_CB p_j),

with X_TC the camera's pose on the tip (hand-eye) and X_WB the board's pose in the base, both unknown. The
fit is Levenberg-Marquardt on the reprojection errors over all of them at once; the parameters'
standard deviations come from the Gauss-Newton covariance s^2 (J^T J)^-1 at the solution.

What the views cannot tell apart, and so is not fitted: the pretension and the mean of the home offsets
(both shift every cable's stretch alike), the cables' stiffness, and the plates' masses (known from the
parts). A shift common to one module's three home offsets changes the tip only where a cable is slack.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from ckm_drake import equilibrium
from ckm_drake.cables import slider_setpoints
from ckm_drake.kinematics import Coordinates, forward_kinematics, to_local
from ckm_drake.limits import Limits
from ckm_drake.params import RobotParams

PHYSICAL = ("spring_rate", "payload_mass", *(f"home_offsets[{k}]" for k in range(9)))
POSES = tuple(
    f"{frame}.{part}[{i}]" for frame in ("board", "camera") for part in ("xyz", "rot") for i in range(3)
)
NAMES = PHYSICAL + POSES
"""The fitted parameters in the vector's order: the robot's, then the board's pose in the base and the
camera's on the tip (positions [m], rotations as a rotation vector [rad] after the initial guess's)."""
STEPS = np.array([0.5, 1e-5] + [1e-6] * 9 + [1e-6] * 12)
"""Finite-difference steps [N/m, kg, m, rad]."""
LARGEST_STEPS = np.array([0.2, 0.05] + [0.001] * 9 + [0.02, 0.02, 0.02, 0.1, 0.1, 0.1] * 2)
"""The most one step of the fit moves each parameter [fraction of the spring rate, kg, m, rad]: where the
linearisation would jump farther (far from the solution), the step is shortened along its direction."""


class RobotCalibrationError(RuntimeError):
    """Views that cannot give a fit (exit 1, not a bad input); the text is one line saying what was seen."""


@dataclasses.dataclass
class BoardView:
    """One static pose: where the sliders stood and what the tip camera saw of the board."""

    name: str
    sliders: np.ndarray
    """(9,) slider positions [m] (the device's)."""
    image_points: np.ndarray
    """(N, 2) corners found [px], OpenCV's pixel centres."""
    object_points: np.ndarray
    """(N, 3) the same corners on the board [m] (its plane z = 0)."""
    X_WT_true: np.ndarray | None = None
    """The tip's true pose (simulation only), for the error report."""


@dataclasses.dataclass
class Camera:
    """A pinhole camera in OpenCV's pixel convention (pixel (0, 0)'s centre at (0, 0))."""

    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, p_C: np.ndarray) -> np.ndarray:
        z = p_C[:, 2]
        return np.stack([self.fx * p_C[:, 0] / z + self.cx, self.fy * p_C[:, 1] / z + self.cy], axis=1)


def _rotation(w) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(w, float).reshape(3, 1))[0]


def _pose(X0: np.ndarray, xyz, rot) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = X0[:3, :3] @ _rotation(rot)
    X[:3, 3] = np.asarray(xyz, float)
    return X


def _inverse(X: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = X[:3, :3].T
    out[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return out


def with_parameters(robot: RobotParams, x) -> RobotParams:
    """``robot`` with the physical entries of ``x`` (the first ``len(PHYSICAL)``)."""
    return dataclasses.replace(
        robot,
        physical=dataclasses.replace(robot.physical, spring_rate=float(x[0]), payload_mass=float(x[1])),
        sliders=dataclasses.replace(robot.sliders, home_offsets=[float(v) for v in x[2:11]]),
    )


class Model:
    """The prediction of every view's corners from the parameter vector (``NAMES``)."""

    def __init__(self, robot: RobotParams, camera: Camera, views: list[BoardView], X_WB0, X_TC0):
        self.robot, self.camera, self.views = robot, camera, views
        self.X_WB0, self.X_TC0 = np.asarray(X_WB0, float), np.asarray(X_TC0, float)
        self._q = [None] * len(views)  # the last equilibria: warm starts

    def initial(self) -> np.ndarray:
        p = self.robot.physical
        return np.concatenate([[p.spring_rate, p.payload_mass], self.robot.sliders.home,
                               self.X_WB0[:3, 3], np.zeros(3), self.X_TC0[:3, 3], np.zeros(3)])  # fmt: skip

    def tips(self, x, views=None) -> list[np.ndarray]:
        """X_WT of each view (default: the model's) under the physical parameters of ``x``."""
        views = self.views if views is None else views
        model = equilibrium.static_model(with_parameters(self.robot, x))
        own = views is self.views
        out = []
        for k, view in enumerate(views):
            solution = equilibrium.solve(model, view.sliders, self._q[k] if own else None)
            if own:
                self._q[k] = solution.q
            out.append(solution.X_WT)
        return out

    def X_WB(self, x) -> np.ndarray:
        return _pose(self.X_WB0, x[11:14], x[14:17])

    def X_TC(self, x) -> np.ndarray:
        return _pose(self.X_TC0, x[17:20], x[20:23])

    def residuals(self, x, tips=None) -> np.ndarray:
        """The reprojection errors [px] of every corner of every view, stacked (u, v)."""
        tips = self.tips(x) if tips is None else tips
        X_WB, X_TC = self.X_WB(x), self.X_TC(x)
        parts = []
        for view, X_WT in zip(self.views, tips, strict=True):
            X_CB = _inverse(X_WT @ X_TC) @ X_WB
            p_C = view.object_points @ X_CB[:3, :3].T + X_CB[:3, 3]
            parts.append((self.camera.project(p_C) - view.image_points).reshape(-1))
        return np.concatenate(parts)

    def jacobian(self, x, free, r0, tips0) -> np.ndarray:
        """d residuals / d x[free], by forward differences (the poses' columns reuse the equilibria)."""
        J = np.empty((len(r0), len(free)))
        for column, i in enumerate(free):
            step = np.zeros_like(x)
            step[i] = STEPS[i]
            tips = None if i < len(PHYSICAL) else tips0
            J[:, column] = (self.residuals(x + step, tips) - r0) / STEPS[i]
        return J


@dataclasses.dataclass
class Fit:
    x: np.ndarray
    std: np.ndarray
    """Standard deviations of ``x`` (0 for a parameter held, inf for one the views do not determine)."""
    free: list[int]
    rms_px: float
    iterations: int
    robot: RobotParams
    X_WB: np.ndarray
    X_TC: np.ndarray


def fit(model: Model, free: list[int], x0=None, *, max_iterations: int = 100, tolerance: float = 1e-9) -> Fit:
    """Levenberg-Marquardt over the parameters ``free`` (indices into ``NAMES``) from ``x0`` (default: the
    model's initial guess). Raises :class:`RobotCalibrationError` where the views leave a free parameter
    undetermined or the fit does not converge."""
    x = model.initial() if x0 is None else np.array(x0, float)
    tips = model.tips(x)
    r = model.residuals(x, tips)
    cost = r @ r
    damping = 1e-3
    converged = False
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        J = model.jacobian(x, free, r, tips)
        A, g = J.T @ J, J.T @ r
        scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
        while True:
            As = A / np.outer(scale, scale)
            step = -np.linalg.solve(As + damping * np.eye(len(free)), g / scale) / scale
            largest = LARGEST_STEPS[free] * np.where(np.asarray(free) == 0, x[0], 1.0)
            step /= max(1.0, np.max(np.abs(step) / largest))
            trial = x.copy()
            trial[free] += step
            trial_tips = model.tips(trial)
            r_trial = model.residuals(trial, trial_tips)
            trial_cost = r_trial @ r_trial
            if np.isfinite(trial_cost) and trial_cost <= cost:
                break
            damping *= 10.0
            if damping > 1e12:
                break
        if damping > 1e12:  # no step lowers the cost: a minimum, to the model's resolution
            converged = True
            break
        shrink = (cost - trial_cost) / max(cost, 1e-300)
        x, tips, r, cost = trial, trial_tips, r_trial, trial_cost
        damping = max(damping / 10.0, 1e-9)
        if np.all(np.abs(step) <= tolerance * (1.0 + np.abs(x[free]))) or shrink < 1e-7:
            converged = True
            break
    if not converged:
        raise RobotCalibrationError(
            f"the fit did not converge in {max_iterations} iterations (reprojection RMS "
            f"{np.sqrt(cost / len(r)):.2f} px over {len(model.views)} views)"
        )
    J = model.jacobian(x, free, r, tips)
    A = J.T @ J
    scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
    U, singular, _ = np.linalg.svd(A / np.outer(scale, scale))
    seen = singular > 1e-9 * singular[0]
    # the directions the views do not see (a module whose cables were never slack: its three home
    # offsets' mean) stay where they started; a parameter with a share in them has no standard deviation
    blind = np.abs(U[:, ~seen]).max(axis=1, initial=0.0) > 1e-3
    undetermined = [NAMES[free[k]] for k in np.flatnonzero(blind)]
    if any(not name.startswith("home_offsets") for name in undetermined):
        raise RobotCalibrationError(
            f"the views leave {', '.join(undetermined)} undetermined: take more poses, spread wider"
        )
    inverse = (U[:, seen] / singular[seen]) @ U[:, seen].T / np.outer(scale, scale)
    dof = max(len(r) - len(free), 1)
    std = np.zeros_like(x)
    std[free] = np.sqrt(np.maximum(np.diag(inverse), 0.0) * (cost / dof))
    std[[free[k] for k in np.flatnonzero(blind)]] = np.inf
    return Fit(
        x=x, std=std, free=list(free), rms_px=float(np.sqrt(cost / len(r))), iterations=iterations,
        robot=with_parameters(model.robot, x), X_WB=model.X_WB(x), X_TC=model.X_TC(x),
    )  # fmt: skip


def initial_board_pose(model: Model, camera: Camera) -> np.ndarray:
    """X_WB from the nominal model and each view's PnP, averaged (the fit's starting point)."""
    x = model.initial()
    positions, rotations = [], []
    for view, X_WT in zip(model.views, model.tips(x), strict=True):
        X_CB = board_in_camera(view, camera)
        X_WB = X_WT @ model.X_TC0 @ X_CB
        positions.append(X_WB[:3, 3])
        rotations.append(X_WB[:3, :3])
    R = sum(rotations)
    U, _, Vt = np.linalg.svd(R)
    X = np.eye(4)
    X[:3, :3] = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    X[:3, 3] = np.mean(positions, axis=0)
    return X


def board_in_camera(view: BoardView, camera: Camera) -> np.ndarray:
    """X_CB of one view by OpenCV's PnP (iterative, from the planar homography)."""
    ok, rvec, tvec = cv2.solvePnP(view.object_points, view.image_points, camera.K, None,
                                  flags=cv2.SOLVEPNP_ITERATIVE)  # fmt: skip
    if not ok:
        raise RobotCalibrationError(
            f"view {view.name}: PnP found no board pose from {len(view.image_points)} corners"
        )
    X = np.eye(4)
    X[:3, :3] = _rotation(rvec.reshape(3))
    X[:3, 3] = tvec.reshape(3)
    return X


def tip_errors(fit_: Fit, views: list[BoardView], camera: Camera) -> np.ndarray:
    """The model's tip position error [m] on ``views``: against the truth where the views have it (a
    simulation), else against the tip the camera sees (X_WB X_CB^-1 X_TC^-1, the fit's board and hand-eye)."""
    model = equilibrium.static_model(fit_.robot)
    errors = []
    for view in views:
        X_WT = equilibrium.solve(model, view.sliders).X_WT
        if view.X_WT_true is not None:
            seen = view.X_WT_true
        else:
            seen = fit_.X_WB @ _inverse(board_in_camera(view, camera)) @ _inverse(fit_.X_TC)
        errors.append(np.linalg.norm(X_WT[:3, 3] - seen[:3, 3]))
    return np.array(errors)


def seen_fraction(camera: Camera, size, X_CB: np.ndarray, points: np.ndarray, *, margin: float = 25.0,
                  max_tilt_deg: float = 50.0) -> float:  # fmt: skip
    """The fraction of the board's ``points`` ((N, 3) on it) in view, ``margin`` [px] inside the image and
    in front of the camera; 0 where the board is seen more than ``max_tilt_deg`` off face on."""
    if X_CB[2, 2] < np.cos(np.radians(max_tilt_deg)):  # the board's back normal against the view axis
        return 0.0
    p_C = points @ X_CB[:3, :3].T + X_CB[:3, 3]
    if np.any(p_C[:, 2] < 0.08):
        return 0.0
    uv = camera.project(p_C)
    return float(np.mean(np.all((uv > margin) & (uv < np.array(size) - margin), axis=1)))


def choose_poses(robot: RobotParams, camera: Camera, size, X_TC, X_WB, points, count: int, *,
                 seed: int, candidates: int = 200000, min_seen: float = 0.6,
                 max_release: float = 0.002, spread: float = 1.3) -> list[np.ndarray]:  # fmt: skip
    """``count`` poses, as slider set-points [m], within every limit, from which the nominal model (gravity
    included) sees at least ``min_seen`` of the board's ``points``, and so do robots ``spread`` times
    softer and heavier, and stiffer and lighter; spread over the workspace:
    farthest-point sampling in slider space among the ones found in ``candidates`` random ones. A pose is
    a bending configuration (each module's curvature uniform in its disc) through the cable map, and in
    half of them each module's three cables are let out together by up to ``max_release`` [m]: where a
    cable goes slack, its home offset is seen absolutely, not only against the module's other two.
    Raises :class:`RobotCalibrationError` where too few see the board."""
    rng = np.random.default_rng(seed)
    kappa = robot.max_bending / np.array(robot.lengths)
    r = kappa * np.sqrt(rng.uniform(0.0, 1.0, (candidates, robot.num_modules)))
    angle = rng.uniform(0.0, 2 * np.pi, (candidates, robot.num_modules))
    u = np.stack([r * np.cos(angle), r * np.sin(angle)], axis=-1).reshape(candidates, -1)
    limits = Limits(robot, Coordinates.BENDING)
    local = to_local(robot, u, Coordinates.BENDING)
    sliders = slider_setpoints(robot, local)
    release = rng.uniform(0.0, max_release, (candidates, robot.num_modules)) * (
        rng.uniform(size=(candidates, 1)) < 0.5
    )
    sliders -= np.repeat(release, 3, axis=1)
    ok = np.all(limits.values(local) <= 1e-12, axis=1)
    ok &= np.all(np.abs(sliders - robot.sliders.home) <= robot.sliders.travel, axis=1)
    # a first look without gravity (the constant-curvature pose), generous, then the equilibrium's
    X_WC = forward_kinematics(robot, u[ok], Coordinates.BENDING) @ X_TC
    centre = X_WB[:3, :3] @ points.mean(axis=0) + X_WB[:3, 3]
    to_centre = centre - X_WC[:, :3, 3]
    distance = np.linalg.norm(to_centre, axis=1)
    facing = np.einsum("ki,ki->k", X_WC[:, :3, 2], to_centre) / distance
    near = np.flatnonzero(ok)[(facing > np.cos(np.radians(40.0))) & (distance > 0.1) & (distance < 0.7)]
    # seen by the nominal robot and by a softer, heavier one and a stiffer, lighter one (the robot being
    # calibrated is not the nominal one: it sags more or less)
    p = robot.physical
    models = [equilibrium.static_model(robot, dataclasses.replace(p, spring_rate=p.spring_rate * k,
                                                                  payload_mass=p.payload_mass * m))
              for k, m in ((1.0, 1.0), (1.0 / spread, spread), (spread, 1.0 / spread))]  # fmt: skip
    found = []
    for k in near:
        for model in models:
            X_WT = equilibrium.solve(model, sliders[k]).X_WT
            if seen_fraction(camera, size, _inverse(X_WT @ X_TC) @ X_WB, points) < min_seen:
                break
        else:
            found.append(k)
    if len(found) < count:
        raise RobotCalibrationError(
            f"{len(found)} of {candidates} random poses within the limits see the board; {count} needed: "
            "move the board where the tip camera sees it, or ask for fewer poses"
        )
    spread = sliders[found]
    chosen = [0]
    gap = np.linalg.norm(spread - spread[0], axis=1)
    while len(chosen) < count:
        k = int(np.argmax(gap))
        chosen.append(k)
        gap = np.minimum(gap, np.linalg.norm(spread - spread[k], axis=1))
    return [sliders[found[k]] for k in chosen]
