"""The jointed robot's static equilibrium under gravity: from the slider positions to the joint angles and
the tip pose (the gravity-aware estimate).

The model is the plant's (``ckm_drake/plant.py``) without its dynamics: per module, universal joints (a
joint about x, a cross, a joint about y) between plates, a torsional spring k_j = (3/2) k d_C^2 on each
joint axis, and three cables that pull only when stretched. A cable's stretch is linear in the joints,

    e_c(q) = sum_j (r_y a_j - r_x b_j) + (s_c - home_c) + T0 / k_c,

with tension k_c max(0, e_c). The masses are the plates', the crosses' and the payload's. The equilibrium
minimises the potential

    U(q) = 1/2 sum_k k_k q_k^2 + 1/2 k_c sum_c max(0, e_c)^2 - sum_b m_b g . c_b(q),

by Newton's method with a line search (warm-started from the last solution, it takes two or three steps).
For a serial chain of revolute joints, with a_k the axis and p_k the origin of joint k and
R_l = sum_{b distal of l} m_b (c_b - p_l), the gravity term's gradient and Hessian are exact:

    dU_g/dq_l = -g . (a_l x R_l),
    d2U_g/dq_k dq_l = -g . ((a_k x a_l) x R_l + a_l x (a_k x R_l))   (k proximal of l, or k = l).
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from ckm_drake.params import PhysicalParams, RobotParams

_jit = numba.njit(cache=True, fastmath=False, nogil=True)

GRAVITY = np.array([0.0, 0.0, -9.81])


@dataclasses.dataclass(frozen=True)
class StaticModel:
    """The arrays of the chain, in order from the base: joint k follows fixed offset ``joint_offset[k]``
    (a translation along z, after the turn ``joint_turn[k]`` about z) from the frame before it and turns
    about its own x (``axis`` 0) or y (1); body b hangs in the frame after joint ``body_joint[b]`` at
    ``body_offset[b]`` (3). The last body is what the gripper holds, at its grasp point, massless unless
    a solve says otherwise."""

    joint_turn: np.ndarray
    joint_offset: np.ndarray
    axis: np.ndarray
    stiffness: np.ndarray
    body_joint: np.ndarray
    body_offset: np.ndarray
    body_mass: np.ndarray
    tip_offset: float
    cable_coeffs: np.ndarray
    """(9, joints): de_c / dq."""
    cable_bias: np.ndarray
    """(9,): e_c at q = 0 with the sliders at home (the pretension's stretch)."""
    home: np.ndarray
    cable_stiffness: float
    gravity: np.ndarray

    @property
    def held_body(self) -> int:
        return len(self.body_mass) - 1


def static_model(
    robot: RobotParams, physical: PhysicalParams | None = None, gravity: bool = True
) -> StaticModel:
    """The chain of ``robot`` with its physical values (default: ``robot.physical``)."""
    phys = physical or robot.physical
    turn, offset, axis, stiffness = [], [], [], []
    body_joint, body_offset, body_mass = [], [], []
    rows = []
    pending_turn, pending_offset = 0.0, 0.0  # from the frame after the last joint to the next joint
    for i, module in enumerate(robot.modules):
        n = module.num_plates - 1
        half = module.length / (2 * n)
        k_joint = 1.5 * phys.spring_rate * module.cable_offset**2
        cables = [
            (module.cable_offset * math.cos(math.radians(b)), module.cable_offset * math.sin(math.radians(b)))
            for b in module.cable_angles_deg
        ]
        for _ in range(n):
            first = len(axis)
            turn.append(pending_turn)
            offset.append(pending_offset + half)
            axis.append(0)
            stiffness.append(k_joint)
            body_joint.append(first)  # the cross, at the joint
            body_offset.append([0.0, 0.0, 0.0])
            body_mass.append(phys.cross_mass)
            turn.append(0.0)
            offset.append(0.0)
            axis.append(1)
            stiffness.append(k_joint)
            body_joint.append(first + 1)  # the plate after it
            body_offset.append([0.0, 0.0, half])
            body_mass.append(module.plate_mass)
            for c, (rx, ry) in enumerate(cables):
                rows.append((3 * i + c, first, ry))
                rows.append((3 * i + c, first + 1, -rx))
            pending_turn, pending_offset = 0.0, half
        if i < robot.num_modules - 1:  # the next module's base plate, on the connector
            d = robot.connector_lengths[i]
            body_joint.append(len(axis) - 1)
            body_offset.append([0.0, 0.0, half + d])
            body_mass.append(robot.modules[i + 1].plate_mass)
            pending_turn, pending_offset = math.radians(robot.connector_turns_deg[i]), half + d
    last_half = robot.modules[-1].length / (2 * (robot.modules[-1].num_plates - 1))
    body_joint.append(len(axis) - 1)  # the payload, above the tip plate
    body_offset.append([0.0, 0.0, last_half + phys.payload_offset])
    body_mass.append(phys.payload_mass)
    body_joint.append(len(axis) - 1)  # what the gripper holds, at its grasp point
    body_offset.append(np.asarray(robot.tools.gripper.X_TE()[:3, 3]) + [0.0, 0.0, last_half])
    body_mass.append(0.0)
    coeffs = np.zeros((3 * robot.num_modules, len(axis)))
    for c, k, v in rows:
        coeffs[c, k] = v
    return StaticModel(
        joint_turn=np.array(turn),
        joint_offset=np.array(offset),
        axis=np.array(axis, np.int64),
        stiffness=np.array(stiffness),
        body_joint=np.array(body_joint, np.int64),
        body_offset=np.array(body_offset, float).reshape(-1, 3),
        body_mass=np.array(body_mass),
        tip_offset=last_half,
        cable_coeffs=coeffs,
        cable_bias=np.full(3 * robot.num_modules, phys.pretension / phys.cable_stiffness),
        home=robot.sliders.home.copy(),
        cable_stiffness=phys.cable_stiffness,
        gravity=GRAVITY.copy() if gravity else np.zeros(3),
    )


def _args(model: StaticModel) -> tuple:
    m = model
    return (m.joint_turn, m.joint_offset, m.axis, m.stiffness, m.body_joint, m.body_offset, m.body_mass,
            m.cable_coeffs, m.cable_stiffness, m.gravity)  # fmt: skip


@dataclasses.dataclass
class Equilibrium:
    q: np.ndarray
    """The joint angles [rad], in the chain's order (module by module, joint by joint, x then y)."""
    X_WT: np.ndarray
    """The tip plate's pose (4x4)."""
    tensions: np.ndarray
    """The cables' tensions [N]."""
    iterations: int
    gradient_norm: float
    """The largest joint torque left unbalanced [N m]."""


def solve(
    model: StaticModel,
    sliders,
    q0=None,
    tolerance: float = 1e-9,
    max_iterations: int = 50,
    held_mass: float = 0.0,
) -> Equilibrium:
    """The equilibrium for the slider positions ``sliders`` [m] (9), from the joint angles ``q0`` (the
    last solution, or straight), with ``held_mass`` [kg] in the gripper. ``tolerance``: on the Newton
    step [rad]."""
    n = len(model.axis)
    q = np.zeros(n) if q0 is None else np.array(q0, float)
    bias = model.cable_bias + np.asarray(sliders, float) - model.home
    args = list(_args(model))
    if held_mass:
        args[6] = model.body_mass.copy()
        args[6][model.held_body] = held_mass
    iterations, grad_norm = _newton(*args, bias, q, tolerance, max_iterations)
    X = np.empty((4, 4))
    _tip(model.joint_turn, model.joint_offset, model.axis, q, model.tip_offset, X)
    stretch = model.cable_coeffs @ q + bias
    return Equilibrium(
        q, X, model.cable_stiffness * np.maximum(stretch, 0.0), int(iterations), float(grad_norm)
    )


def joint_angles(robot: RobotParams, q) -> np.ndarray:
    """The chain's q as (modules, joints, 2), the layout of ``plant.bending_from_joint_angles``."""
    return np.asarray(q, float).reshape(robot.num_modules, -1, 2)


@_jit
def _rotate(R, axis, angle, out):
    """out = R @ Rot_axis(angle) (axis 0: x, 1: y, 2: z)."""
    c, s = math.cos(angle), math.sin(angle)
    for r in range(3):
        if axis == 0:
            out[r, 0] = R[r, 0]
            out[r, 1] = c * R[r, 1] + s * R[r, 2]
            out[r, 2] = -s * R[r, 1] + c * R[r, 2]
        elif axis == 1:
            out[r, 0] = c * R[r, 0] - s * R[r, 2]
            out[r, 1] = R[r, 1]
            out[r, 2] = s * R[r, 0] + c * R[r, 2]
        else:
            out[r, 0] = c * R[r, 0] + s * R[r, 1]
            out[r, 1] = -s * R[r, 0] + c * R[r, 1]
            out[r, 2] = R[r, 2]


@_jit
def _frames(turn, offset, axis, q, R_out, p_out):
    """The frame after each joint in the world: rotation (n, 3, 3) and origin (n, 3)."""
    R = np.eye(3)
    p = np.zeros(3)
    tmp = np.empty((3, 3))
    for k in range(q.shape[0]):
        if turn[k] != 0.0:
            _rotate(R, 2, turn[k], tmp)
            R[:, :] = tmp
        for r in range(3):
            p[r] += R[r, 2] * offset[k]
        _rotate(R, axis[k], q[k], tmp)
        R[:, :] = tmp
        R_out[k] = R
        p_out[k] = p


@_jit
def _tip(turn, offset, axis, q, tip_offset, X):
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    _frames(turn, offset, axis, q, R, p)
    X[:, :] = 0.0
    X[:3, :3] = R[n - 1]
    for r in range(3):
        X[r, 3] = p[n - 1, r] + R[n - 1, r, 2] * tip_offset
    X[3, 3] = 1.0


@_jit
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@_jit
def _energy(turn, offset, axis, stiffness, body_joint, body_offset, body_mass, coeffs, k_cable, gravity,
            bias, q, grad, hess, want_derivatives):  # fmt: skip
    """U(q); with ``want_derivatives`` also its gradient and Hessian (into grad, hess)."""
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    _frames(turn, offset, axis, q, R, p)
    U = 0.0
    for k in range(n):
        U += 0.5 * stiffness[k] * q[k] * q[k]
    stretch = bias.copy()
    for c in range(stretch.shape[0]):
        for k in range(n):
            stretch[c] += coeffs[c, k] * q[k]
        if stretch[c] > 0.0:
            U += 0.5 * k_cable * stretch[c] * stretch[c]
    # the bodies' first moments beyond each joint: S_l = sum m c, M_l = sum m (suffix sums over the chain)
    S = np.zeros((n, 3))
    M = np.zeros(n)
    for b in range(body_mass.shape[0]):
        j = body_joint[b]
        m = body_mass[b]
        o = body_offset[b]
        c0 = p[j, 0] + R[j, 0, 0] * o[0] + R[j, 0, 1] * o[1] + R[j, 0, 2] * o[2]
        c1 = p[j, 1] + R[j, 1, 0] * o[0] + R[j, 1, 1] * o[1] + R[j, 1, 2] * o[2]
        c2 = p[j, 2] + R[j, 2, 0] * o[0] + R[j, 2, 1] * o[1] + R[j, 2, 2] * o[2]
        U -= m * (gravity[0] * c0 + gravity[1] * c1 + gravity[2] * c2)
        S[j, 0] += m * c0
        S[j, 1] += m * c1
        S[j, 2] += m * c2
        M[j] += m
    if not want_derivatives:
        return U
    for k in range(n - 2, -1, -1):
        S[k] += S[k + 1]
        M[k] += M[k + 1]
    moment = np.empty((n, 3))
    axes = np.empty((n, 3))
    for k in range(n):
        for r in range(3):
            moment[k, r] = S[k, r] - M[k] * p[k, r]
            axes[k, r] = R[k, r, axis[k]]
    hess[:, :] = 0.0
    for k in range(n):
        grad[k] = stiffness[k] * q[k]
        hess[k, k] = stiffness[k]
    for c in range(stretch.shape[0]):
        if stretch[c] > 0.0:
            for k in range(n):
                grad[k] += k_cable * stretch[c] * coeffs[c, k]
                for m in range(n):
                    hess[k, m] += k_cable * coeffs[c, k] * coeffs[c, m]
    t1 = np.empty(3)
    t2 = np.empty(3)
    t3 = np.empty(3)
    for l in range(n):  # noqa: E741
        _cross(axes[l], moment[l], t1)
        grad[l] -= gravity[0] * t1[0] + gravity[1] * t1[1] + gravity[2] * t1[2]
        for k in range(l + 1):
            _cross(axes[k], axes[l], t1)
            _cross(t1, moment[l], t2)  # (a_k x a_l) x R_l
            _cross(axes[k], moment[l], t1)
            _cross(axes[l], t1, t3)  # a_l x (a_k x R_l)
            h = -(gravity[0] * (t2[0] + t3[0]) + gravity[1] * (t2[1] + t3[1]) + gravity[2] * (t2[2] + t3[2]))
            hess[k, l] += h
            if k != l:
                hess[l, k] += h
    return U


@_jit
def _cholesky_solve(A, b, out):
    """Solves A x = b for a symmetric A; False where A is not positive definite."""
    n = b.shape[0]
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if s <= 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    y = np.empty(n)
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
    return True


@_jit
def _newton(turn, offset, axis, stiffness, body_joint, body_offset, body_mass, coeffs, k_cable, gravity,
            bias, q, tolerance, max_iterations):  # fmt: skip
    """Minimises U from q (in place); returns (iterations, the gradient's largest entry)."""
    n = q.shape[0]
    grad = np.empty(n)
    hess = np.empty((n, n))
    step = np.empty(n)
    trial = np.empty(n)
    dummy_g = np.empty(n)
    dummy_h = np.empty((1, 1))
    args = (turn, offset, axis, stiffness, body_joint, body_offset, body_mass, coeffs, k_cable, gravity, bias)
    it = 0
    while it < max_iterations:
        it += 1
        U = _energy(*args, q, grad, hess, True)
        shift = 0.0
        while not _cholesky_solve(hess, -grad, step):  # not convex here: a damped step
            shift = max(2.0 * shift, 1e-6 * np.abs(hess).max())
            for k in range(n):
                hess[k, k] += shift
        slope = 0.0
        for k in range(n):
            slope += grad[k] * step[k]
        t = 1.0
        while True:
            for k in range(n):
                trial[k] = q[k] + t * step[k]
            if _energy(*args, trial, dummy_g, dummy_h, False) <= U + 1e-4 * t * slope or t < 1e-6:
                break
            t *= 0.5
        largest = 0.0
        for k in range(n):
            largest = max(largest, abs(t * step[k]))
            q[k] = trial[k]
        if largest < tolerance:
            break
    _energy(*args, q, grad, hess, True)
    return it, np.abs(grad).max()
