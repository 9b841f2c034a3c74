"""Compiled loops behind ``arc.py`` and ``kinematics.py`` (numba, cached on disk).

The formulas are documented where they are used (``arc.py``): a module's pose is
R = I + g K + h K^2, p = l (h theta_x, h theta_y, g) with K = [(-theta_y, theta_x, 0)]x; the robot
chains module poses with the fixed connector transforms D_i. Everything here works on flat batches:
local coordinates (N, M, 3) = (theta_x, theta_y, l) per module.
"""

from __future__ import annotations

import math

import numba
import numpy as np

SERIES_BELOW = 0.05  # below this bending angle the Taylor series (to theta^6) replace the closed forms

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


@_jit
def even_functions(t):
    """g = sin t / t, h = (1 - cos t) / t^2, g1 = g'(t) / t, h1 = h'(t) / t, smooth at t = 0."""
    if abs(t) < SERIES_BELOW:
        t2 = t * t
        g = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0))
        h = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0))
        g1 = -1.0 / 3.0 + t2 * (1.0 / 30.0 - t2 * (1.0 / 840.0 - t2 / 45360.0))
        h1 = -1.0 / 12.0 + t2 * (1.0 / 180.0 - t2 * (1.0 / 6720.0 - t2 / 453600.0))
        return g, h, g1, h1
    inv2 = 1.0 / (t * t)
    g = math.sin(t) / t
    s = math.sin(0.5 * t)
    h = 2.0 * s * s * inv2
    return g, h, (math.cos(t) - g) * inv2, (g - 2.0 * h) * inv2


@_jit
def module_transform(tx, ty, length, T):
    """Writes X_BE of one module into T (4, 4); returns (g, h, g1, h1)."""
    t2 = tx * tx + ty * ty
    g, h, g1, h1 = even_functions(math.sqrt(t2))
    T[0, 0] = 1.0 - h * tx * tx
    T[0, 1] = -h * tx * ty
    T[1, 0] = T[0, 1]
    T[1, 1] = 1.0 - h * ty * ty
    T[0, 2] = g * tx
    T[1, 2] = g * ty
    T[2, 0] = -g * tx
    T[2, 1] = -g * ty
    T[2, 2] = 1.0 - h * t2
    T[0, 3] = length * h * tx
    T[1, 3] = length * h * ty
    T[2, 3] = length * g
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0
    return g, h, g1, h1


@_jit
def module_derivatives(tx, ty, length, T, dT):
    """Writes X_BE into T and dX_BE / d(theta_x, theta_y, l) into dT (3, 4, 4)."""
    g, h, g1, h1 = module_transform(tx, ty, length, T)
    t2 = tx * tx + ty * ty
    dT[:] = 0.0
    for k in range(2):
        # d/da with a = theta_x (k = 0) or theta_y (k = 1), b the other; dg/da = a g1, dh/da = a h1.
        a, b = (tx, ty) if k == 0 else (ty, tx)
        i, j = (0, 1) if k == 0 else (1, 0)
        dT[k, i, i] = -a * (h1 * a * a + 2.0 * h)
        dT[k, i, j] = -b * (h1 * a * a + h)
        dT[k, j, i] = dT[k, i, j]
        dT[k, j, j] = -a * h1 * b * b
        dT[k, i, 2] = g1 * a * a + g
        dT[k, j, 2] = a * g1 * b
        dT[k, 2, i] = -dT[k, i, 2]
        dT[k, 2, j] = -dT[k, j, 2]
        dT[k, 2, 2] = -a * (h1 * t2 + 2.0 * h)
        dT[k, i, 3] = length * (h + h1 * a * a)
        dT[k, j, 3] = length * h1 * a * b
        dT[k, 2, 3] = length * g1 * a
    dT[2, 0, 3] = h * tx
    dT[2, 1, 3] = h * ty
    dT[2, 2, 3] = g


@_jit
def batch_module_transforms(local):
    """X_BE for local coordinates (N, 3) -> (N, 4, 4)."""
    n = local.shape[0]
    out = np.empty((n, 4, 4))
    for k in range(n):
        module_transform(local[k, 0], local[k, 1], local[k, 2], out[k])
    return out


@_jit
def batch_module_derivatives(local):
    """X_BE (N, 4, 4) and dX_BE (N, 3, 4, 4) for local coordinates (N, 3)."""
    n = local.shape[0]
    T = np.empty((n, 4, 4))
    dT = np.empty((n, 3, 4, 4))
    for k in range(n):
        module_derivatives(local[k, 0], local[k, 1], local[k, 2], T[k], dT[k])
    return T, dT


@_jit
def _matmul4(A, B, out):
    for r in range(4):
        for c in range(4):
            s = 0.0
            for m in range(4):
                s += A[r, m] * B[m, c]
            out[r, c] = s


@_jit
def robot_fk(local, D):
    """Tool pose X_WE (N, 4, 4) of local coordinates (N, M, 3) with fixed transforms D (M, 4, 4)."""
    n, M = local.shape[0], local.shape[1]
    out = np.empty((n, 4, 4))
    T = np.empty((4, 4))
    A = np.empty((4, 4))
    B = np.empty((4, 4))
    for k in range(n):
        P = np.eye(4)
        for i in range(M):
            module_transform(local[k, i, 0], local[k, i, 1], local[k, i, 2], T)
            _matmul4(P, T, A)
            _matmul4(A, D[i], B)
            P[:] = B
        out[k] = P
    return out


@_jit
def robot_jacobian(local, D, arc):
    """X_WE (N, 4, 4) and the geometric Jacobian [v; w] (N, 6, n) over arc or bending coordinates.

    Column maps from local (theta_x, theta_y, l) to the coordinates, per module:
    arc (phi, kappa, l): d/dphi = -ty d/dtx + tx d/dty, d/dkappa = l (c d/dtx + s d/dty),
    d/dl = d/dl|theta + kappa (c d/dtx + s d/dty); bending (kx, ky): d/dkx = l d/dtx, d/dky = l d/dty.
    """
    n, M = local.shape[0], local.shape[1]
    k_per = 3 if arc else 2
    X = np.empty((n, 4, 4))
    J = np.empty((n, 6, M * k_per))
    T = np.empty((M, 4, 4))
    dT = np.empty((M, 3, 4, 4))
    P = np.empty((M, 4, 4))
    S = np.empty((M, 4, 4))
    A = np.empty((4, 4))
    B = np.empty((4, 4))
    jl = np.empty((6, 3))
    for k in range(n):
        for i in range(M):
            module_derivatives(local[k, i, 0], local[k, i, 1], local[k, i, 2], T[i], dT[i])
        P[0] = np.eye(4)
        for i in range(M - 1):
            _matmul4(P[i], T[i], A)
            _matmul4(A, D[i], P[i + 1])
        _matmul4(P[M - 1], T[M - 1], A)
        _matmul4(A, D[M - 1], X[k])
        S[M - 1] = D[M - 1]
        for i in range(M - 2, -1, -1):
            _matmul4(T[i + 1], S[i + 1], A)
            _matmul4(D[i], A, S[i])
        R = X[k, :3, :3]
        for i in range(M):
            for c in range(3):
                _matmul4(P[i], dT[i, c], A)
                _matmul4(A, S[i], B)
                for r in range(3):
                    jl[r, c] = B[r, 3]
                # [w]x = dR R^T: w = (Om21, Om02, Om10)
                w0 = w1 = w2 = 0.0
                for m in range(3):
                    w0 += B[2, m] * R[1, m]
                    w1 += B[0, m] * R[2, m]
                    w2 += B[1, m] * R[0, m]
                jl[3, c], jl[4, c], jl[5, c] = w0, w1, w2
            tx, ty, length = local[k, i, 0], local[k, i, 1], local[k, i, 2]
            base = i * k_per
            if arc:
                theta = math.sqrt(tx * tx + ty * ty)
                phi = math.atan2(ty, tx)
                cp, sp = math.cos(phi), math.sin(phi)
                kappa = theta / length
                for r in range(6):
                    J[k, r, base] = -ty * jl[r, 0] + tx * jl[r, 1]
                    J[k, r, base + 1] = length * (cp * jl[r, 0] + sp * jl[r, 1])
                    J[k, r, base + 2] = jl[r, 2] + kappa * (cp * jl[r, 0] + sp * jl[r, 1])
            else:
                for r in range(6):
                    J[k, r, base] = length * jl[r, 0]
                    J[k, r, base + 1] = length * jl[r, 1]
    return X, J
