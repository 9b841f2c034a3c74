"""The gravity-aware estimate's cost: one static-equilibrium solve (``ckm_drake/equilibrium.py``) from the
slider positions, from straight (what the estimator does every control step) and warm-started from a
nearby solution, and the estimator LeafSystem's output evaluation around it.

Run: .venv/bin/python bench/equilibrium.py   (target: 1 ms a step at the 100 Hz control rate)
"""

import dataclasses

import numpy as np
from _timing import median_seconds, size

from ckm_drake import equilibrium
from ckm_drake.cables import robot_cable_lengths, slider_displacements
from ckm_drake.kinematics import Coordinates, to_local
from ckm_drake.params import PhysicalParams, RobotParams
from systems.slider_state_estimator import SliderStateEstimator


def main() -> None:
    robot = RobotParams()
    robot = dataclasses.replace(robot, physical=PhysicalParams(payload_mass=0.18, payload_offset=0.03))
    model = equilibrium.static_model(robot)
    rng = np.random.default_rng(0)
    poses = [rng.uniform(-1, 1, 6) * 3.0 for _ in range(size(50, 2))]
    local = [to_local(robot, u, Coordinates.BENDING) for u in poses]
    sliders = [slider_displacements(robot, robot_cable_lengths(robot, x)) for x in local]
    cold, warm, steps_cold, steps_warm = [], [], [], []
    for s in sliders:
        eq = equilibrium.solve(model, s)
        steps_cold.append(eq.iterations)
        cold.append(median_seconds(lambda s=s: equilibrium.solve(model, s), 50))
        nudged = s + 1e-4  # the next control step's sliders: 0.1 mm on
        steps_warm.append(equilibrium.solve(model, nudged, q0=eq.q).iterations)
        warm.append(median_seconds(lambda s=nudged, q=eq.q: equilibrium.solve(model, s, q0=q), 50))
    estimator = SliderStateEstimator(robot)
    context = estimator.CreateDefaultContext()
    port = estimator.GetInputPort("slider_status")
    k = [0]

    def step():
        k[0] += 1
        port.FixValue(context, sliders[k[0] % len(sliders)])
        estimator.GetOutputPort("X_WT").Eval(context)
        estimator.GetOutputPort("estimated_bending").Eval(context)

    system = median_seconds(step, 200)
    print(f"{len(sliders)} random poses (bending up to 3/m a coordinate, 180 g of tools), 24 joints:")
    print(f"  solve from straight: median {1e3 * np.median(cold):.3f} ms, worst {1e3 * max(cold):.3f} ms, "
          f"{np.median(steps_cold):.0f} Newton steps (max {max(steps_cold)})")  # fmt: skip
    print(f"  warm-started (0.1 mm on): median {1e3 * np.median(warm):.3f} ms, "
          f"{np.median(steps_warm):.0f} steps (max {max(steps_warm)})")  # fmt: skip
    print(f"  SliderStateEstimator, both outputs of a new input: median {1e3 * system:.3f} ms (target 1 ms)")


if __name__ == "__main__":
    main()
