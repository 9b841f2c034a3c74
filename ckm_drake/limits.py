"""The limits of the arc parameters (paper Table 2) and of the springs (section 2.2), as constraints.

Per module, in local coordinates (theta_x, theta_y, l), every constraint reads c(local) <= 0:

- the bending angle: theta_x^2 + theta_y^2 - theta_max^2 (theta = kappa l in [0, 90 deg]);
- each cable and spring i, both ways: +/-(l - l0 - d_C (theta_x cos b_i + theta_y sin b_i)) - travel
  (the compression springs allow +/-20 mm);
- the backbone length, both ways, in the paper's variable-length form only.

kappa >= 0 holds by construction (theta is a norm) and phi is taken modulo 360 degrees.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ckm_drake.kinematics import Coordinates, coordinate_map, to_local
from ckm_drake.params import RobotParams


class LimitError(ValueError):
    """A configuration outside the robot's limits."""


@dataclasses.dataclass(frozen=True)
class Constraint:
    module: int
    name: str


class Limits:
    """Evaluates the limits of a robot in either coordinate set.

    The cable, spring and length constraints are linear in the local coordinates, c = A x + b with x
    the flattened (theta_x, theta_y, l) of all modules; the bending constraint is quadratic.
    """

    def __init__(self, params: RobotParams, coords: Coordinates):
        self.params = params
        self.coords = coords
        self._theta_max = params.max_bending
        self._travel = params.limits.spring_travel
        variable_length = coords is Coordinates.ARC
        M = params.num_modules
        rows, offsets, names = [], [], []
        for i, module in enumerate(params.modules):
            angles = [(f"cable L{j + 1}", a) for j, a in enumerate(module.cable_angles_deg)]
            angles += [(f"spring L{j + 4}", a) for j, a in enumerate(module.spring_angles_deg)]
            for label, angle in angles:
                b = np.radians(angle)
                # length change: delta = l - l0 - d_C (tx cos b + ty sin b), bounded by +/- travel
                n = np.zeros(3 * M)
                n[3 * i : 3 * i + 3] = [-module.cable_offset * np.cos(b), -module.cable_offset * np.sin(b), 1]
                rows += [-n, n]
                offsets += [module.length - self._travel, -module.length - self._travel]
                names += [(i, f"{label} shortening"), (i, f"{label} lengthening")]
            if variable_length:
                n = np.zeros(3 * M)
                n[3 * i + 2] = 1.0
                rows += [-n, n]
                offsets += [params.limits.min_length, -params.limits.max_length]
                names += [(i, "length minimum"), (i, "length maximum")]
        self._A = np.array(rows)
        self._b = np.array(offsets)
        if coords is Coordinates.BENDING:
            # local = L u + l0 is linear in the bending coordinates: fold L into A for a fast path.
            lengths = np.array(params.lengths)
            L = np.zeros((3 * M, 2 * M))
            l0 = np.zeros(3 * M)
            for i, length in enumerate(lengths):
                L[3 * i, 2 * i] = L[3 * i + 1, 2 * i + 1] = length
                l0[3 * i + 2] = length
            self._A_u = self._A @ L
            self._b_u = self._b + self._A @ l0
            self._lengths_sq = np.repeat(lengths**2, 2)
        self.constraints = [Constraint(i, "bending angle") for i in range(M)] + [
            Constraint(i, n) for i, n in names
        ]

    def values(self, local) -> np.ndarray:
        """Constraint values c (..., K), bending angles first; feasible where all c <= 0."""
        local = np.asarray(local, float)
        bend = local[..., 0] ** 2 + local[..., 1] ** 2 - self._theta_max**2
        flat = local.reshape(local.shape[:-2] + (-1,))
        return np.concatenate([bend, flat @ self._A.T + self._b], -1)

    def gradients(self, q) -> np.ndarray:
        """dc/dq for every constraint, shape (K, n), at one configuration q."""
        if self.coords is Coordinates.BENDING:  # bends 2 l^2 u, the rest constant
            q = np.asarray(q, float)
            bend = np.zeros((self.params.num_modules, len(q)))
            for i in range(len(bend)):
                bend[i, 2 * i : 2 * i + 2] = 2 * self._lengths_sq[2 * i : 2 * i + 2] * q[2 * i : 2 * i + 2]
            return np.concatenate([bend, self._A_u])
        local = to_local(self.params, q, self.coords, signed_kappa=True)
        C = coordinate_map(self.params, local, self.coords)  # (M, 3, k)
        M, k = C.shape[0], C.shape[-1]
        G_local = np.zeros((M + len(self._A), 3 * M))
        for i in range(M):
            G_local[i, 3 * i : 3 * i + 2] = 2 * local[i, :2]
        G_local[M:] = self._A
        blocks = np.zeros((3 * M, k * M))
        for i in range(M):
            blocks[3 * i : 3 * i + 3, k * i : k * i + k] = C[i]
        return G_local @ blocks

    def flat_values(self, q) -> np.ndarray:
        """Constraint values (K,) at one configuration q (same order as ``constraints``)."""
        if self.coords is Coordinates.BENDING:
            q = np.asarray(q, float)
            bend = (q * q * self._lengths_sq).reshape(-1, 2).sum(-1) - self._theta_max**2
            return np.concatenate([bend, self._A_u @ q + self._b_u])
        return self.values(to_local(self.params, q, self.coords, signed_kappa=True))

    def along(self, q, dq):
        """Coefficients (c0, c1, c2) with c(q + s dq) = c0 + s (c1 + s c2) for all s, in the bending
        coordinates (None in the arc parameters, where c is not polynomial along a line)."""
        if self.coords is not Coordinates.BENDING:
            return None
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        w = self._lengths_sq
        zeros = np.zeros(len(self._A_u))
        c1 = np.concatenate([(2 * w * q * dq).reshape(-1, 2).sum(-1), self._A_u @ dq])
        c2 = np.concatenate([(w * dq * dq).reshape(-1, 2).sum(-1), zeros])
        return self.flat_values(q), c1, c2

    def is_feasible(self, q, tol: float = 1e-12) -> bool:
        return bool(np.all(self.flat_values(q) <= tol))

    def validate(self, q) -> None:
        """Raises LimitError naming every violated limit, its value and the allowed range."""
        local = to_local(self.params, q, self.coords)
        c = self.values(local)
        msgs = []
        for k in np.flatnonzero(c > 1e-12):
            con = self.constraints[k]
            tx, ty, length = local[con.module]
            label = f"module {con.module + 1}"
            if con.name == "bending angle":
                msgs.append(
                    f"{label} bending angle theta = {np.degrees(np.hypot(tx, ty)):.3f} deg; "
                    f"allowed: [0, {np.degrees(self._theta_max):.1f}] deg"
                )
            elif con.name.startswith("length"):
                lim = self.params.limits
                msgs.append(
                    f"{label} length l = {length:.5f} m; allowed: [{lim.min_length}, {lim.max_length}] m"
                )
            else:
                over = c[k] + self._travel
                msgs.append(
                    f"{label} {con.name}: {over * 1000:.2f} mm; allowed: at most {self._travel * 1000:.1f} mm"
                )
        if msgs:
            raise LimitError("configuration outside the robot's limits: " + "; ".join(msgs))


def validate_config(params: RobotParams, q, coords: Coordinates = Coordinates.ARC) -> None:
    """Raises ValueError or LimitError for a configuration that is malformed or outside the limits."""
    Limits(params, coords).validate(q)
