"""Resolved rates (paper eq. 23-24) inside the limits, and whole-robot inverse kinematics.

    q_dot = J+ x_dot + (I - J+ J) eps,    J+ = W^-1 J^T (J W^-1 J^T + lambda^2 I)^-1

The damping lambda grows smoothly from 0 as the smallest singular value of J W^-1/2 drops below
``singular_threshold`` (Nakamura and Hanafusa's damped least squares), so the step stays bounded at
singularities. A step that would leave the limits is handled in two stages, and both are reported:
limits the step would cross are made equality constraints on q_dot (the robot slides along them), and
a step still leaving the feasible set is scaled down to its boundary.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np

from ckm_drake.arc import UnreachableError
from ckm_drake.kinematics import (
    Coordinates,
    canonical_arc_config,
    num_coordinates,
    paper_jacobian,
    paper_task,
    ray_plane_jacobian,
    ray_plane_point,
    tool_jacobian,
)
from ckm_drake.limits import Limits
from ckm_drake.params import RobotParams


class Task(enum.Enum):
    POSITION = "position"  # [v_x, v_y, v_z] of the tool point
    PAPER = "paper"  # [v_x, v_y, v_z, theta_t1 rate, theta_t2 rate], paper eq. 22
    GEOMETRIC = "geometric"  # [v; omega], 6 rows
    LASER_DOT = "laser_dot"  # [x, y] rates of where the tool's +z ray meets the plane z = plane_height


TASK_ROWS = {Task.POSITION: 3, Task.PAPER: 5, Task.GEOMETRIC: 6, Task.LASER_DOT: 2}


def damped_pseudoinverse(J, weights=None, damping: float = 0.0):
    """Paper eq. 24 with damping: W^-1 J^T (J W^-1 J^T + damping^2 I)^-1. ``weights`` is diag(W)."""
    J = np.asarray(J, float)
    w_inv = np.ones(J.shape[-1]) if weights is None else 1.0 / np.asarray(weights, float)
    JW = J * w_inv
    A = JW @ J.T + damping**2 * np.eye(J.shape[0])
    return JW.T @ np.linalg.inv(A)


@dataclasses.dataclass
class ResolvedRateConfig:
    task: Task = Task.GEOMETRIC
    weights: list[float] | None = None
    """diag(W) of eq. 24, one per coordinate; None is the identity (least squares)."""
    singular_threshold: float = 1e-3
    """Smallest singular value of J W^-1/2 below which damping starts (J in m and rad per coordinate;
    with bending coordinates in 1/m a typical smallest singular value is 4e-3)."""
    max_damping: float = 1e-3
    """Damping lambda reached at a singular Jacobian."""
    plane_height: float = 0.0
    """Height [m] of the plane the LASER_DOT task's ray meets."""
    rows: list[int] | None = None
    """Rows of the task to control (e.g. [0, 1, 3, 4] of the paper's task: x, y and both tangent angles,
    z left free); None controls all."""


@dataclasses.dataclass
class RateStep:
    """One resolved-rate step and what the limits did to it."""

    q_dot: np.ndarray
    q_next: np.ndarray
    scale: float
    """Fraction of the limit-respecting step taken (1 unless it still had to be scaled)."""
    active_limits: list[str]
    """Limits held as equality constraints in this step, as 'module i: name'."""
    damping: float
    sigma_min: float

    @property
    def saturated(self) -> bool:
        return self.scale < 1.0 or bool(self.active_limits)


class ResolvedRates:
    """Resolved-rate steps for one robot, task and coordinate set."""

    def __init__(
        self,
        params: RobotParams,
        coords: Coordinates = Coordinates.BENDING,
        config: ResolvedRateConfig | None = None,
        X_TE=None,
    ):
        self.params = params
        self.coords = coords
        self.config = config or ResolvedRateConfig()
        self.X_TE = None if X_TE is None else np.asarray(X_TE, float)
        self.limits = Limits(params, coords)
        self.n = num_coordinates(params, coords)
        rows = self.config.rows
        if rows is not None and (not rows or min(rows) < 0 or max(rows) >= TASK_ROWS[self.config.task]):
            raise ValueError(
                f"rows = {rows}; allowed: indices into the {TASK_ROWS[self.config.task]} task rows"
            )
        w = self.config.weights
        if w is not None and (len(w) != self.n or min(w) <= 0):
            raise ValueError(f"weights must be {self.n} positive numbers; got {w}")
        self._w_isqrt = None if w is None else 1.0 / np.sqrt(np.asarray(w, float))

    @property
    def num_rows(self) -> int:
        rows = self.config.rows
        return TASK_ROWS[self.config.task] if rows is None else len(rows)

    def jacobian(self, q):
        """The tool pose X_WE and the task Jacobian at q (the selected rows)."""
        task = self.config.task
        if task is Task.PAPER:
            X, J = paper_jacobian(self.params, q, self.coords, self.X_TE)
        elif task is Task.LASER_DOT:
            X, J = tool_jacobian(self.params, q, self.coords, self.X_TE)
            J = ray_plane_jacobian(X, J, self.config.plane_height)[1][:2]
        else:
            X, J = tool_jacobian(self.params, q, self.coords, self.X_TE)
            J = J[:3] if task is Task.POSITION else J
        return X, (J if self.config.rows is None else J[self.config.rows])

    def task_value(self, X_WE):
        """Task coordinates of a tool pose (position, or the paper's position and tangent angles)."""
        if self.config.task is Task.PAPER:
            x = paper_task(X_WE)
        elif self.config.task is Task.LASER_DOT:
            x = ray_plane_point(X_WE, self.config.plane_height)[:2]
        else:
            x = np.asarray(X_WE)[:3, 3]
        return x if self.config.rows is None else x[self.config.rows]

    def rates(self, J, x_dot, secondary=None):
        """q_dot of eq. 23 for one Jacobian; returns (q_dot, damping, sigma_min).

        With Js = J W^-1/2 and A = Js Js^T (whose eigenvalues are the squared singular values of Js),
        J+ x = W^-1/2 Js^T (A + lambda^2 I)^-1 x is eq. 24 with damping.
        """
        cfg = self.config
        w_isqrt = self._w_isqrt
        Js = J if w_isqrt is None else J * w_isqrt
        A = Js @ Js.T
        m = A.shape[0]
        sigma_min = float(np.sqrt(max(np.linalg.eigvalsh(A)[0], 0.0))) if m <= Js.shape[1] else 0.0
        damping = 0.0
        if sigma_min < cfg.singular_threshold:
            damping = cfg.max_damping * np.sqrt(1.0 - (sigma_min / cfg.singular_threshold) ** 2)
        A[np.diag_indices(m)] += damping * damping
        rhs = np.asarray(x_dot, float)
        if secondary is not None:
            eps = np.asarray(secondary, float)
            if w_isqrt is not None:
                eps = eps / w_isqrt
            y = np.linalg.solve(A, np.stack([rhs, Js @ eps], -1))
            q_dot = Js.T @ y[:, 0] + eps - Js.T @ y[:, 1]  # J+ x_dot + (I - J+ J) eps
        else:
            q_dot = Js.T @ np.linalg.solve(A, rhs)
        if w_isqrt is not None:
            q_dot = q_dot * w_isqrt
        return q_dot, damping, sigma_min

    def step(self, q, x_dot, dt: float, secondary=None, J=None) -> RateStep:
        """One step of length dt [s] from q towards the task velocity x_dot, inside the limits."""
        q = np.asarray(q, float)
        if J is None:
            _, J = self.jacobian(q)
        x_dot = np.asarray(x_dot, float)
        if x_dot.shape != (J.shape[0],):
            raise ValueError(f"x_dot must have {J.shape[0]} entries; got shape {x_dot.shape}")
        if not np.all(np.isfinite(x_dot)):
            raise ValueError(f"x_dot has a non-finite entry: {x_dot.tolist()}")
        active: list[int] = []
        P = None  # projector onto the tangent space of the active limits
        for _ in range(self.n + 1):
            if P is None:
                q_dot, damping, sigma_min = self.rates(J, x_dot, secondary)
            else:
                q_dot, damping, sigma_min = self.rates(J @ P, x_dot, secondary)
                q_dot = P @ q_dot
            scale = self._feasible_fraction(q, q_dot * dt, active)
            if scale >= 1.0:
                break
            blocking = self._blocking(q + scale * dt * q_dot, q_dot, active)
            if not blocking:
                break
            active += blocking
            G = self.limits.gradients(q + scale * dt * q_dot)[active]
            P = np.eye(self.n) - np.linalg.pinv(G) @ G
        q_next = q + scale * dt * q_dot
        if active:
            q_next = self._restore(q_next, active)
        if self.coords is Coordinates.ARC:
            q_next = canonical_arc_config(q_next)  # a module passing through straight flips phi, not kappa
        names = [
            f"module {self.limits.constraints[k].module + 1}: {self.limits.constraints[k].name}"
            for k in active
        ]
        return RateStep(q_dot, q_next, scale, names, damping, sigma_min)

    def _restore(self, q_next, active):
        """Moves q_next back onto the active limits it crossed to second order (a Gauss-Newton step).

        The constraints are held to first order by the projection; their curvature in the coordinates
        (the bending disc, the arc parameters' trigonometry) would otherwise leave the step outside.
        """
        c = self.limits.flat_values(q_next)[active]
        if np.all(c <= 0):
            return q_next
        G = self.limits.gradients(q_next)[active]
        corrected = q_next - np.linalg.pinv(G) @ np.maximum(c, 0.0)
        return corrected if self.limits.is_feasible(corrected, tol=1e-12) else q_next

    def _blocking(self, q_at, q_dot, active, tol: float = 1e-9):
        c = self.limits.flat_values(q_at)
        G = self.limits.gradients(q_at)
        return [k for k in range(len(c)) if k not in active and c[k] > -tol and G[k] @ q_dot > 0]

    def _feasible_fraction(self, q, dq, active=(), iterations: int = 30) -> float:
        """Largest s in [0, 1] with q + s dq inside the limits, up to the second-order excess of the
        limits already held (``active``), which :meth:`_restore` removes."""

        slack = np.zeros(len(self.limits.constraints))
        slack[list(active)] = 1e-6
        line = self.limits.along(q, dq)
        if line is None:

            def ok(s):
                return bool(np.all(self.limits.flat_values(q + s * dq) - slack <= 1e-12))
        else:
            c0, c1, c2 = line
            c0 = c0 - slack
            rising = (c0 > 1e-12) | (c1 > 0) | (c2 > 0)  # the others stay below c0 <= 1e-12 for s >= 0
            c0, c1, c2 = c0[rising], c1[rising], c2[rising]

            def ok(s):  # the same values, from their polynomial along the step
                return not len(c0) or (c0 + s * (c1 + s * c2)).max() <= 1e-12

        if ok(1.0):
            return 1.0
        lo, hi = 0.0, 1.0
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            if ok(mid):
                lo = mid
            else:
                hi = mid
        return lo


def inverse_kinematics(
    params: RobotParams,
    p_WE_target,
    *,
    tool_axis_target=None,
    q0=None,
    X_TE=None,
    tolerance: float = 1e-6,
    max_iterations: int = 300,
    restarts: int = 8,
    seed: int = 0,
):
    """Bending coordinates u that put the tool at p_WE_target [m] (and its z axis along a target axis).

    Iterates limit-respecting resolved rates (damped Newton steps) from q0 and then from random
    feasible starts. Raises UnreachableError, with the closest residual found, if none converges.
    """
    target = np.asarray(p_WE_target, float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"target must be 3 finite numbers [m]; got {np.asarray(p_WE_target).tolist()}")
    axis = None
    if tool_axis_target is not None:
        axis = np.asarray(tool_axis_target, float)
        norm = np.linalg.norm(axis)
        if axis.shape != (3,) or not np.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"tool axis must be a non-zero 3-vector; got {axis.tolist()}")
        axis = axis / norm
    config = ResolvedRateConfig(task=Task.POSITION if axis is None else Task.GEOMETRIC)
    rr = ResolvedRates(params, Coordinates.BENDING, config, X_TE)
    rng = np.random.default_rng(seed)
    starts = [np.zeros(rr.n) if q0 is None else np.asarray(q0, float)]
    kmax = params.max_bending / np.asarray(params.lengths)
    for _ in range(restarts):
        u = rng.uniform(-1, 1, (params.num_modules, 2)) * 0.5 * kmax[:, None] / np.sqrt(2)
        starts.append(u.reshape(-1))
    best = (np.inf, None)
    for q in starts:
        for _ in range(max_iterations):
            X, J = rr.jacobian(q)
            e = target - X[:3, 3]
            if axis is not None:
                e = np.concatenate([e, np.cross(X[:3, 2], axis)])
            err = np.linalg.norm(e)
            if err < best[0]:
                best = (err, q.copy())
            if err < tolerance:
                return q
            step = rr.step(q, e, 1.0, J=J)
            if np.linalg.norm(step.q_next - q) < 1e-12:
                break
            q = step.q_next
    raise UnreachableError(
        f"no configuration inside the limits reaches target {target.tolist()} m"
        + ("" if axis is None else f" with tool axis {axis.tolist()}")
        + f"; closest residual {best[0]:.4g} (tolerance {tolerance:g})"
    )
