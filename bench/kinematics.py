"""Kinematics benchmark: prints single-call medians, batch throughput and the analytic-Jacobian speed-up.

Run: .venv/bin/python bench/kinematics.py   (targets: FK + Jacobian + resolved-rate step < 100 us median;
batch FK > 1e6 configurations per second)
"""

import time

import numpy as np
from _timing import median_seconds, size

from ckm_drake.kinematics import Coordinates, arc_to_bending_config, forward_kinematics, tool_jacobian
from ckm_drake.params import PAPER_START_Q, RobotParams
from ckm_drake.resolved_rates import ResolvedRateConfig, ResolvedRates, Task


def median_us(f, repeats: int = 2000) -> float:
    return median_seconds(f, repeats) * 1e06


def main() -> None:
    params = RobotParams()
    u = arc_to_bending_config(params, PAPER_START_Q)
    rr = ResolvedRates(params, Coordinates.BENDING, ResolvedRateConfig(task=Task.GEOMETRIC))
    twist = np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0])

    def chain():
        _, J = rr.jacobian(u)
        return rr.step(u, twist, 1e-3, J=J)

    def finite_difference_jacobian(h=1e-6):
        cols = []
        for i in range(6):
            e = np.zeros(6)
            e[i] = h
            cols.append(
                forward_kinematics(params, u + e, Coordinates.BENDING)[:3, 3]
                - forward_kinematics(params, u - e, Coordinates.BENDING)[:3, 3]
            )
        return np.stack(cols, -1) / (2 * h)

    fk = median_us(lambda: forward_kinematics(params, u, Coordinates.BENDING))
    fkj = median_us(lambda: tool_jacobian(params, u, Coordinates.BENDING))
    step = median_us(chain)
    fd = median_us(finite_difference_jacobian, 500)
    print(f"forward kinematics, one call:                 {fk:8.1f} us median")
    print(f"FK + analytic Jacobian, one call:             {fkj:8.1f} us median")
    print(f"FK + Jacobian + resolved-rate step:           {step:8.1f} us median (target < 100 us)")
    print(f"finite-difference Jacobian (12 FK calls):     {fd:8.1f} us median")
    print(f"speed-up of analytic over finite differences: {fd / fkj:8.1f} x")
    rng = np.random.default_rng(0)
    for n in (size(10_000, 100), size(1_000_000, 1000)):
        U = rng.uniform(-4.0, 4.0, (n, 6))
        forward_kinematics(params, U[:10], Coordinates.BENDING)
        t = time.perf_counter()
        forward_kinematics(params, U, Coordinates.BENDING)
        rate = n / (time.perf_counter() - t)
        print(f"batch FK over {n:>9,d} configurations:     {rate:10.3g} configurations/s (target > 1e6)")
    U = rng.uniform(-4.0, 4.0, (size(100_000, 100), 6))
    t = time.perf_counter()
    tool_jacobian(params, U, Coordinates.BENDING)
    rate = len(U) / (time.perf_counter() - t)
    print(f"batch FK + Jacobian over 100,000:            {rate:10.3g} configurations/s")


if __name__ == "__main__":
    main()
