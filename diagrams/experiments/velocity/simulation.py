"""The paper's velocity-kinematics simulation (section 3.2, Figure 14, Table 3).

From the start configuration (kappa, phi, l) = (0.003 /mm, 0, 170 mm), (0.002 /mm, pi/2, 170 mm),
(0.001 /mm, pi/2, 170 mm) the tip is driven for 4 s at 20 mm/s along +y, and along +x, with the
tangent-angle rates held at zero (the paper's 5-row task, eq. 22). The error of each endpoint is
reference minus reached, the sign the paper's Table 3 uses.

Two controllers are run:

- ``paper``: the paper's 9 arc parameters (l free), open-loop integration of eq. 23 (no feedback);
- ``fixed_length``: the 6 bending coordinates of the inextensible backbone, with the task error fed
  back (closed-loop inverse kinematics, x_dot_cmd = x_dot_ref + gain (x_ref - x)).

Either can hold the tangent angles (``task="paper"``) or the position alone (``task="position"``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ckm_drake.kinematics import Coordinates, arc_to_bending_config, forward_kinematics
from ckm_drake.params import PAPER_START_Q, RobotParams, require_positive
from ckm_drake.resolved_rates import ResolvedRateConfig, ResolvedRates, Task

# Table 3 of the paper, in mm: rows t = 0..4 s of [X, Y, Z, X_error, Y_error, Z_error].
PAPER_TABLE3_MM = {
    "+y": [
        [279.6, -101.5, 586.8, None, None, None],
        [281.6, -79.38, 591.0, -1.8, -2.12, -4.2],
        [282.7, -57.43, 594.4, -3.1, -4.07, -7.6],
        [283.5, -36.03, 596.8, -3.9, -5.47, -10.0],
        [283.6, -16.42, 598.4, -4.0, -5.08, -11.5],
    ],
    "+x": [
        [279.6, -101.5, 586.8, None, None, None],
        [298.4, -103.5, 575.5, 1.2, -2.0, 11.3],
        [316.7, -105.3, 563.3, 2.9, -3.8, 23.5],
        [334.3, -106.7, 551.2, 5.3, -1.4, 35.6],
        [351.2, -107.7, 538.4, 8.4, -2.4, 48.4],
    ],
}

DIRECTIONS = {"+y": np.array([0.0, 1.0, 0.0]), "+x": np.array([1.0, 0.0, 0.0])}


@dataclasses.dataclass
class VelocityRun:
    direction: str
    mode: str
    task: str
    times: np.ndarray  # (K,) [s]
    positions: np.ndarray  # (K, 3) reached tip positions [m]
    references: np.ndarray  # (K, 3) start + v t [m]
    saturated_steps: int
    configurations: np.ndarray  # (K, n) configuration at each recorded time

    @property
    def errors(self) -> np.ndarray:
        """Reference minus reached [m], as in the paper's Table 3."""
        return self.references - self.positions

    def table_mm(self) -> list[list[float]]:
        rows = []
        for p, e in zip(self.positions * 1000, self.errors * 1000, strict=True):
            rows.append([*p.tolist(), *e.tolist()])
        return rows


def run_velocity_kinematics(
    params: RobotParams,
    direction: str = "+y",
    *,
    mode: str = "fixed_length",
    task: str = "paper",
    speed: float = 0.020,
    duration: float = 4.0,
    dt: float = 1e-3,
    feedback_gain: float = 20.0,
    record_every: float = 1.0,
    q_start=PAPER_START_Q,
) -> VelocityRun:
    """Drives the tip at ``speed`` [m/s] along ``direction`` for ``duration`` [s]."""
    if direction not in DIRECTIONS:
        raise ValueError(f"direction = {direction!r}; allowed: {sorted(DIRECTIONS)}")
    if mode not in ("paper", "fixed_length"):
        raise ValueError(f"mode = {mode!r}; allowed: 'paper', 'fixed_length'")
    if task not in ("paper", "position"):
        raise ValueError(f"task = {task!r}; allowed: 'paper' (position and tangent angles), 'position'")
    for name, value in (("speed", speed), ("duration", duration), ("dt", dt)):
        require_positive(name, value)
    if mode == "paper":
        coords, q, gain = Coordinates.ARC, np.array(q_start, float), 0.0
    else:
        coords, q, gain = Coordinates.BENDING, arc_to_bending_config(params, q_start), feedback_gain
    rr = ResolvedRates(params, coords, ResolvedRateConfig(task=Task(task)))
    rr.limits.validate(q)
    X0 = forward_kinematics(params, q, coords)
    x0 = rr.task_value(X0)
    v = DIRECTIONS[direction] * speed
    if task == "paper":
        v = np.concatenate([v, [0.0, 0.0]])
    steps = int(round(duration / dt))
    every = int(round(record_every / dt))
    times, positions, configs = [0.0], [X0[:3, 3]], [q.copy()]
    saturated = 0
    for k in range(1, steps + 1):
        X, J = rr.jacobian(q)
        x_ref = x0 + v * (k - 1) * dt
        x_dot = v + gain * (x_ref - rr.task_value(X))
        step = rr.step(q, x_dot, dt, J=J)
        saturated += step.saturated
        q = step.q_next
        if k % every == 0:
            times.append(k * dt)
            positions.append(forward_kinematics(params, q, coords)[:3, 3])
            configs.append(q.copy())
    times = np.array(times)
    references = X0[:3, 3] + np.outer(times, DIRECTIONS[direction] * speed)
    return VelocityRun(
        direction, mode, task, times, np.array(positions), references, saturated, np.array(configs)
    )
