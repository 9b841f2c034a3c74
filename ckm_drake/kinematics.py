"""Forward and velocity kinematics of the CKM manipulator (paper eq. 11-22).

Frames: W is the robot base (the base plate of CKM1, z up the backbone); B_i is the base of module i;
T is the tip (the end plate of the last module); E is a tool frame fixed in T by ``X_TE`` (a camera, a
laser, a gripper); a 4x4 ``X_AB`` is the pose of frame B in frame A.

Configurations come in two coordinate sets, both flat vectors:

- ``arc``: the paper's q = [phi1, kappa1, l1, phi2, kappa2, l2, phi3, kappa3, l3] (eq. 15), rad, 1/m, m;
- ``bending``: the fixed-length form u = [kx1, ky1, kx2, ky2, kx3, ky3] = kappa_i (cos phi_i, sin phi_i)
  [1/m] with each l_i held at its module's length. It is smooth at the straight pose, matches the
  inextensible backbone of the hardware and the Drake model, and is what the controllers use.

Internally each module is described by its local coordinates (theta_x, theta_y, l), see ``arc.py``.
All functions broadcast over leading batch dimensions of the configuration.
"""

from __future__ import annotations

import enum
import functools

import numpy as np

from ckm_drake import _kernels
from ckm_drake.arc import bending_transform
from ckm_drake.params import RobotParams


class Coordinates(enum.Enum):
    ARC = "arc"
    BENDING = "bending"


def num_coordinates(params: RobotParams, coords: Coordinates) -> int:
    return params.num_modules * (3 if coords is Coordinates.ARC else 2)


def _check_config(params: RobotParams, q, coords: Coordinates) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    n = num_coordinates(params, coords)
    if q.shape[-1:] != (n,):
        raise ValueError(f"{coords.value} configuration must have {n} entries; got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"configuration has a non-finite entry: {q.tolist()}")
    return q


def to_local(params: RobotParams, q, coords: Coordinates, signed_kappa: bool = False) -> np.ndarray:
    """Per-module (theta_x, theta_y, l), shape (..., modules, 3). ``signed_kappa`` takes kappa < 0 as the
    arc bent the other way (an integrator's trial step across the straight pose) instead of refusing it."""
    q = _check_config(params, q, coords)
    M = params.num_modules
    if coords is Coordinates.ARC:
        a = q.reshape(q.shape[:-1] + (M, 3))
        phi, kappa, length = a[..., 0], a[..., 1], a[..., 2]
        if np.any(length <= 0):
            raise ValueError(f"arc lengths l must be > 0; got {length.tolist()}")
        if not signed_kappa and np.any(kappa < 0):
            raise ValueError(f"curvatures kappa must be >= 0 (paper Table 2); got {kappa.tolist()}")
        theta = kappa * length
        local = np.empty(a.shape)
        local[..., 0] = theta * np.cos(phi)
        local[..., 1] = theta * np.sin(phi)
        local[..., 2] = length
        return local
    lengths = np.array(params.lengths)
    local = np.empty(q.shape[:-1] + (M, 3))
    local[..., :2] = q.reshape(q.shape[:-1] + (M, 2)) * lengths[:, None]
    local[..., 2] = lengths
    return local


def from_local(params: RobotParams, local, coords: Coordinates) -> np.ndarray:
    """Inverse of :func:`to_local` (for ``bending``, l is dropped; phi is 0 where straight)."""
    local = np.asarray(local, float)
    tx, ty, length = local[..., 0], local[..., 1], local[..., 2]
    if coords is Coordinates.ARC:
        phi = np.mod(np.arctan2(ty, tx), 2 * np.pi)
        kappa = np.hypot(tx, ty) / length
        out = np.stack([phi, kappa, length], -1)
    else:
        out = np.stack([tx / length, ty / length], -1)
    return out.reshape(out.shape[:-2] + (-1,))


def arc_to_bending_config(params: RobotParams, q_arc) -> np.ndarray:
    """The paper's 9 arc parameters -> the 6 bending coordinates (lengths dropped)."""
    return from_local(params, to_local(params, q_arc, Coordinates.ARC), Coordinates.BENDING)


def canonical_arc_config(q_arc) -> np.ndarray:
    """The same arcs with every kappa >= 0: (phi, -kappa, l) is (phi + pi, kappa, l), which an integration
    that passes a module through straight produces."""
    q = np.array(q_arc, float)
    a = q.reshape(q.shape[:-1] + (-1, 3))
    flip = a[..., 1] < 0
    a[..., 1] = np.abs(a[..., 1])
    a[..., 0] = np.where(flip, np.mod(a[..., 0] + np.pi, 2 * np.pi), a[..., 0])
    return q


def bending_to_arc_config(params: RobotParams, u) -> np.ndarray:
    """The 6 bending coordinates -> the paper's 9 arc parameters, l at each module's length."""
    return from_local(params, to_local(params, u, Coordinates.BENDING), Coordinates.ARC)


def _connectors(params: RobotParams, X_TE) -> np.ndarray:
    """The fixed transform after each module: the connectors, then the tool (or identity), (M, 4, 4)."""
    D = _connector_stack(tuple(params.connector_lengths), tuple(params.connector_turns_deg)).copy()
    if X_TE is not None:
        D[-1] = X_TE
    return D


@functools.lru_cache(maxsize=64)
def _connector_stack(lengths: tuple, turns_deg: tuple) -> np.ndarray:
    D = np.empty((len(lengths) + 1, 4, 4))
    for i, (d, turn) in enumerate(zip(lengths, turns_deg, strict=True)):
        c, s = np.cos(np.radians(turn)), np.sin(np.radians(turn))
        D[i] = [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, d], [0.0, 0.0, 0.0, 1.0]]
    D[-1] = np.eye(4)
    return D


def _flat(local):
    return np.ascontiguousarray(local.reshape((-1,) + local.shape[-2:]))


def forward_kinematics(params: RobotParams, q, coords: Coordinates = Coordinates.ARC, X_TE=None):
    """Paper eq. 13, T_m = Ts1 Td1 Ts2 Td2 Ts3: the 4x4 pose X_WT of the tip (or X_WE with a tool)."""
    local = to_local(params, q, coords)
    X = _kernels.robot_fk(_flat(local), _connectors(params, X_TE))
    return X.reshape(local.shape[:-2] + (4, 4))


def module_base_poses(params: RobotParams, q, coords: Coordinates = Coordinates.ARC):
    """X_WB_i for every module base and then X_WT of the tip, shape (..., modules + 1, 4, 4)."""
    local = to_local(params, q, coords)
    D = _connectors(params, None)
    poses = [np.broadcast_to(np.eye(4), local.shape[:-2] + (4, 4))]
    for i in range(params.num_modules):
        T = bending_transform(local[..., i, 0], local[..., i, 1], local[..., i, 2])
        poses.append(poses[-1] @ T @ D[i])
    return np.stack(poses, -3)


def plate_poses(params: RobotParams, q, coords: Coordinates = Coordinates.ARC):
    """Poses X_WP of every plate of every module, shape (..., modules, plates, 4, 4).

    Plate j of a module sits at arc fraction j / (plates - 1) of the constant-curvature arc.
    """
    local = to_local(params, q, coords)
    P = module_base_poses(params, q, coords)
    result = []
    for i, module in enumerate(params.modules):
        s = np.linspace(0.0, 1.0, module.num_plates)
        tx, ty, length = (local[..., i, k][..., None] * s for k in range(3))
        result.append(P[..., i, None, :, :] @ bending_transform(tx, ty, length))
    return np.stack(result, -4)


def coordinate_map(params: RobotParams, local, coords: Coordinates):
    """d(local)/d(coords) per module, shape (..., modules, 3, k)."""
    tx, ty, length = local[..., 0], local[..., 1], local[..., 2]
    zero = np.zeros_like(tx)
    if coords is Coordinates.BENDING:
        return np.stack(
            [np.stack([length, zero], -1), np.stack([zero, length], -1), np.stack([zero, zero], -1)],
            -2,
        )
    theta = np.hypot(tx, ty)
    phi = np.arctan2(ty, tx)
    c, s = np.cos(phi), np.sin(phi)
    kappa = theta / length
    one = np.ones_like(tx)
    return np.stack(
        [
            np.stack([-ty, length * c, kappa * c], -1),
            np.stack([tx, length * s, kappa * s], -1),
            np.stack([zero, zero, one], -1),
        ],
        -2,
    )


def tool_jacobian(params: RobotParams, q, coords: Coordinates = Coordinates.ARC, X_TE=None):
    """X_WE and the geometric Jacobian of the tool frame: rows [v_WE; w_WE] in W, shape (..., 6, n).

    The twist ordering is the paper's [v; omega] (Drake's SpatialVelocity is [omega; v]).
    """
    local = to_local(params, q, coords)
    X, J = _kernels.robot_jacobian(_flat(local), _connectors(params, X_TE), coords is Coordinates.ARC)
    batch = local.shape[:-2]
    return X.reshape(batch + (4, 4)), J.reshape(batch + J.shape[-2:])


def tangent_angles(R_WE):
    """Paper eq. 18: theta_t = [atan(t_y / t_z), atan(t_x / t_z)] of the tool z axis t (atan2 forms)."""
    t = np.asarray(R_WE)[..., :, 2]
    return np.stack([np.arctan2(t[..., 1], t[..., 2]), np.arctan2(t[..., 0], t[..., 2])], -1)


def paper_jacobian(params: RobotParams, q, coords: Coordinates = Coordinates.ARC, X_TE=None):
    """Paper eq. 22: X_WE and the 5-row Jacobian of [p_x, p_y, p_z, theta_t1, theta_t2] (..., 5, n).

    The last two rows are rates of the tangent angles of eq. 18 (eq. 19-21), not angular velocity.
    """
    X, J = tool_jacobian(params, q, coords, X_TE)
    t = X[..., :3, 2]
    # dt/dq = w x t = -[t]x w, column by column.
    tx, ty, tz = t[..., 0, None], t[..., 1, None], t[..., 2, None]
    w0, w1, w2 = J[..., 3, :], J[..., 4, :], J[..., 5, :]
    dtx, dty, dtz = w1 * tz - w2 * ty, w2 * tx - w0 * tz, w0 * ty - w1 * tx
    out = np.empty(J.shape[:-2] + (5, J.shape[-1]))
    out[..., :3, :] = J[..., :3, :]
    out[..., 3, :] = (tz * dty - ty * dtz) / (tz**2 + ty**2)
    out[..., 4, :] = (tz * dtx - tx * dtz) / (tz**2 + tx**2)
    return X, out


def paper_task(X_WE):
    """The paper's task vector [p_x, p_y, p_z, theta_t1, theta_t2] of a tool pose (eq. 22)."""
    X_WE = np.asarray(X_WE)
    return np.concatenate([X_WE[..., :3, 3], tangent_angles(X_WE[..., :3, :3])], -1)


def ray_plane_intersection(p_WE, t_W, height: float) -> np.ndarray:
    """Where the ray from p_WE along t_W meets the horizontal plane z = height, (x, y, z) in W; NaN where
    it misses (the ray is parallel to the plane or points away from it)."""
    p_WE, t_W = np.asarray(p_WE, float), np.asarray(t_W, float)
    tz = t_W[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(tz > 1e-9, (height - p_WE[..., 2]) / np.where(tz > 1e-9, tz, 1.0), np.nan)
    s = np.where(s > 0, s, np.nan)
    return p_WE + s[..., None] * t_W


def ray_plane_point(X_WE, height: float) -> np.ndarray:
    """Where the tool's +z ray (a laser beam) meets the horizontal plane z = height, (x, y, z) in W."""
    X_WE = np.asarray(X_WE)
    d = ray_plane_intersection(X_WE[..., :3, 3], X_WE[..., :3, 2], height)
    if np.any(np.isnan(d)):
        raise ValueError(
            f"the tool's +z ray does not reach the plane z = {height} m (it points away from it)"
        )
    return d


def ray_plane_jacobian(X_WE, J, height: float):
    """The ray's point on the plane z = height and its Jacobian (3, n), from the tool's geometric Jacobian.

    With d = p + s t, s = (h - p_z) / t_z, dt/dq = w x t: dd/dq = dp/dq + s dt/dq + t ds/dq and
    ds/dq = -(dp_z/dq t_z + (h - p_z) dt_z/dq) / t_z^2.
    """
    X_WE, J = np.asarray(X_WE), np.asarray(J)
    p, t = X_WE[:3, 3], X_WE[:3, 2]
    d = ray_plane_point(X_WE, height)
    s = (height - p[2]) / t[2]
    Jv, Jw = J[:3], J[3:]
    dt = np.cross(Jw, t, axisa=0, axisb=0, axisc=0)
    ds = -(Jv[2] * t[2] + (height - p[2]) * dt[2]) / t[2] ** 2
    return d, Jv + s * dt + np.outer(t, ds)
