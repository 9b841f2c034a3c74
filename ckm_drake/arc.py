"""Constant-curvature kinematics of one CKM (paper eq. 1-11), smooth through kappa = 0.

Two coordinate sets describe a module's shape:

- the paper's arc parameters (phi, kappa, l): bending plane angle [rad], curvature [1/m], arc length [m];
- the bending vector (theta_x, theta_y) = kappa * l * (cos phi, sin phi) [rad], with l. It has no
  singularity at the straight pose (phi is undefined there), so the control code works in it.

The base frame B of a module has z along the backbone tangent at the base; its tip frame E is B moved
along the arc and turned by R_BE = Rz(phi) Ry(theta) Rz(-phi) (eq. 11), which is the rotation about the
axis (-sin phi, cos phi, 0) by theta, i.e. exp([rho]x) with rho = (-theta_y, theta_x, 0). With
g = sin(theta)/theta and h = (1 - cos theta)/theta^2, both even and smooth in theta,

    R_BE = I + g [rho]x + h [rho]x^2,    p_BE = l * (theta_x h, theta_y h, g).

All functions broadcast over leading batch dimensions.
"""

from __future__ import annotations

import numpy as np

from ckm_drake import _kernels


def even_functions(theta):
    """g = sin t / t, h = (1 - cos t) / t^2 and g1 = g'/t, h1 = h'/t, smooth through t = 0 (arrays)."""
    t = np.asarray(theta, float)
    out = np.array([_kernels.even_functions(x) for x in t.reshape(-1)]).reshape(t.shape + (4,))
    return tuple(np.moveaxis(out, -1, 0))


def _local(theta_x, theta_y, length):
    arrays = np.broadcast_arrays(
        np.asarray(theta_x, float), np.asarray(theta_y, float), np.asarray(length, float)
    )
    return np.stack(arrays, -1)


def bending_transform(theta_x, theta_y, length):
    """The 4x4 pose X_BE (..., 4, 4) of the tip frame E in the base frame B [m]."""
    local = _local(theta_x, theta_y, length)
    flat = np.ascontiguousarray(local.reshape(-1, 3))
    return _kernels.batch_module_transforms(flat).reshape(local.shape[:-1] + (4, 4))


def bending_transform_derivatives(theta_x, theta_y, length):
    """X_BE and its partial derivatives dX_BE (..., 3, 4, 4) over (theta_x, theta_y, l)."""
    local = _local(theta_x, theta_y, length)
    T, dT = _kernels.batch_module_derivatives(np.ascontiguousarray(local.reshape(-1, 3)))
    return T.reshape(local.shape[:-1] + (4, 4)), dT.reshape(local.shape[:-1] + (3, 4, 4))


def arc_to_bending(phi, kappa, length):
    """(phi, kappa, l) -> (theta_x, theta_y, l)."""
    phi, kappa, length = (np.asarray(a, float) for a in (phi, kappa, length))
    theta = kappa * length
    return theta * np.cos(phi), theta * np.sin(phi), length


def arc_transform(phi, kappa, length):
    """Paper eq. 11: the 4x4 tip pose X_BE of one CKM from its arc parameters (phi, kappa, l)."""
    return bending_transform(*arc_to_bending(phi, kappa, length))


class UnreachableError(ValueError):
    """A target that no allowed configuration reaches."""


def arc_inverse(p_BE, max_bending: float = np.pi):
    """Paper eq. 2-5: the arc parameters (phi, kappa, l) whose tip is at the point p_BE [m].

    Uses atan2 forms that are exact through the straight pose: the arc from the origin tangent to z
    through p subtends theta = 2 atan2(rho, z), rho = |p_xy|, and l = |p| (theta/2) / sin(theta/2).
    Raises UnreachableError for points that need a bending angle above ``max_bending`` [rad] or that lie
    at the base.
    """
    p = np.asarray(p_BE, dtype=float)
    if p.shape[-1] != 3:
        raise ValueError(f"p_BE must have shape (..., 3); got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"p_BE has a non-finite entry: {p.tolist()}")
    rho = np.hypot(p[..., 0], p[..., 1])
    dist = np.linalg.norm(p, axis=-1)
    if np.any(dist <= 1e-12):
        raise UnreachableError("p_BE is at the module base; no arc of positive length ends there")
    theta = 2.0 * np.arctan2(rho, p[..., 2])
    if np.any(theta > max_bending + 1e-12):
        worst = float(np.max(theta))
        raise UnreachableError(
            f"p_BE = {p.tolist()} needs a bending angle of {np.degrees(worst):.2f} deg; "
            f"allowed: [0, {np.degrees(max_bending):.2f}] deg"
        )
    half = 0.5 * theta
    length = dist / np.sinc(half / np.pi)  # np.sinc(x) = sin(pi x) / (pi x)
    phi = np.mod(np.arctan2(p[..., 1], p[..., 0]), 2 * np.pi)
    return phi, theta / length, length
