"""Plant benchmark: real-time factor of the tendon-mode plant at 1 and 2 ms, kinematic mode, and the
settling time of a step in the slider set-points.

Run: .venv/bin/python bench/plant.py   (target: at least 3x real time at 2 ms)
"""

import time

import numpy as np
from _timing import SMOKE, size
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.cables import robot_cable_lengths, slider_displacements
from ckm_drake.kinematics import Coordinates, arc_to_bending_config, to_local
from ckm_drake.params import PAPER_START_Q, RobotParams
from ckm_drake.plant import PlantParams
from diagrams.stations.sim import add_sim_station

ROBOT = RobotParams()
U = arc_to_bending_config(ROBOT, PAPER_START_Q)
SETPOINTS = slider_displacements(ROBOT, robot_cable_lengths(ROBOT, to_local(ROBOT, U, Coordinates.BENDING)))


def build(**kw):
    builder = DiagramBuilder()
    add_sim_station(builder, ROBOT, PlantParams(**kw))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    return diagram, simulator, simulator.get_mutable_context()


def tendon_rtf(time_step: float, duration: float = 0.1 if SMOKE else 5.0) -> float:
    diagram, simulator, context = build(time_step=time_step)
    diagram.GetInputPort("robot.slider_command").FixValue(context, SETPOINTS)
    simulator.Initialize()
    t = time.perf_counter()
    simulator.AdvanceTo(duration)
    return duration / (time.perf_counter() - t)


def kinematic_updates_per_second(n: int = size(2000, 20)) -> float:
    diagram, simulator, context = build(mode="kinematic")
    port = diagram.GetInputPort("robot.bending_command")
    out = diagram.GetOutputPort("robot.X_WT")
    t = time.perf_counter()
    for k in range(n):
        port.FixValue(context, U * np.sin(k / n))
        out.Eval(context)
    return n / (time.perf_counter() - t)


def settling_time(tolerance: float = 0.02) -> float:
    """Time for the estimated bending to enter and stay within 2 % of its final value after a step."""
    diagram, simulator, context = build(gravity=False)
    diagram.GetInputPort("robot.slider_command").FixValue(context, SETPOINTS)
    port = diagram.GetOutputPort("robot.estimated_bending")
    times, values = [], []
    for k in range(1, size(201, 6)):
        simulator.AdvanceTo(0.02 * k)
        times.append(context.get_time())
        values.append(port.Eval(context).copy())
    values = np.array(values)
    err = np.linalg.norm(values - values[-1], axis=1) / np.linalg.norm(values[-1])
    outside = np.flatnonzero(err > tolerance)
    return times[outside[-1] + 1] if len(outside) else 0.0


def main() -> None:
    for dt in (2e-3, 1e-3):
        rtf = tendon_rtf(dt)
        print(
            f"tendon mode, gravity on, {dt * 1e3:.0f} ms step: {rtf:5.2f}x real time (target >= 3x at 2 ms)"
        )
    print(f"kinematic mode: {kinematic_updates_per_second():8.0f} pose updates/s")
    print(f"settling time of a step to the paper's start pose (2 %): {settling_time():.2f} s")


if __name__ == "__main__":
    main()
