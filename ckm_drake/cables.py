"""Cable lengths of a CKM (paper eq. 6-10) and the inverse map, and the nine slider displacements.

Cable i sits at angle beta_i on the plate, at distance d_C from the centre. With phi_Ci = beta_i - phi
(eq. 7 with beta = 90, 210, 330 deg), its arc length is l_Ci = l - theta d_C cos(phi_Ci) (eq. 9 as the
reading notes correct it), which in the bending vector is linear:

    l_Ci = l - d_C (theta_x cos beta_i + theta_y sin beta_i).

Because the three cos beta_i (and sin beta_i) sum to zero, l is the mean of the three (eq. 6).
A slider displacement is positive when the slider pulls its cable in: s_i = l0 - l_Ci.
"""

from __future__ import annotations

import numpy as np

from ckm_drake.arc import arc_to_bending
from ckm_drake.params import CkmParams, RobotParams


def _cable_directions(module: CkmParams) -> np.ndarray:
    beta = np.radians(np.asarray(module.cable_angles_deg, float))
    return np.stack([np.cos(beta), np.sin(beta)], -1)  # (3, 2)


def module_cable_lengths(module: CkmParams, theta_x, theta_y, length):
    """The three cable lengths l_C1..3 [m] (..., 3) of one module in bending coordinates."""
    D = _cable_directions(module)
    theta = np.stack(np.broadcast_arrays(np.asarray(theta_x, float), np.asarray(theta_y, float)), -1)
    return np.asarray(length, float)[..., None] - module.cable_offset * (theta @ D.T)


def module_arc_cable_lengths(module: CkmParams, phi, kappa, length):
    """Paper eq. 6-10: cable lengths from the arc parameters (phi, kappa, l)."""
    return module_cable_lengths(module, *arc_to_bending(phi, kappa, length))


def module_bending_from_cables(module: CkmParams, cable_lengths):
    """Inverse of :func:`module_cable_lengths`: (theta_x, theta_y, l) from three cable lengths.

    Exact for any three lengths (three equations, three unknowns); l is their mean (eq. 6).
    """
    lc = np.asarray(cable_lengths, float)
    if lc.shape[-1] != 3:
        raise ValueError(f"cable_lengths must have shape (..., 3); got {lc.shape}")
    D = _cable_directions(module)
    M = np.concatenate([np.ones((3, 1)), -module.cable_offset * D], axis=1)  # [l, tx, ty] -> lc
    sol = np.linalg.solve(M, lc[..., None])[..., 0] if lc.ndim > 1 else np.linalg.solve(M, lc)
    return sol[..., 1], sol[..., 2], sol[..., 0]


def robot_cable_lengths(params: RobotParams, bending):
    """All cable lengths (..., 3 * modules) from per-module (theta_x, theta_y, l), shape (..., modules, 3).

    Each module's cables bend only that module: the cables of distal modules run through the proximal
    ones inside spring sheaths (paper section 3.1), so they do not change length with proximal bending.
    """
    b = np.asarray(bending, float)
    parts = [
        module_cable_lengths(m, b[..., i, 0], b[..., i, 1], b[..., i, 2])
        for i, m in enumerate(params.modules)
    ]
    return np.concatenate(parts, axis=-1)


def slider_displacements(params: RobotParams, cable_lengths):
    """Slider displacements s = l0 - l_C [m] (positive pulls the cable in)."""
    l0 = np.repeat(np.asarray(params.lengths, float), 3)
    return l0 - np.asarray(cable_lengths, float)


def slider_setpoints(params: RobotParams, local):
    """The sliders' set-points [m] (..., 3 * modules) that hold per-module (theta_x, theta_y, l): home plus
    the displacement of each cable's length."""
    return params.sliders.home + slider_displacements(params, robot_cable_lengths(params, local))
