"""`ckm show`: the robot in Meshcat with sliders for each module's bending or for the nine sliders."""

import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.params import RobotParams
from ckm_drake.plant import PlantParams
from diagrams.runner import new_meshcat
from diagrams.stations.sim import add_sim_station


def add_sliders(meshcat, robot: RobotParams, by: str) -> list[str]:
    """Adds Meshcat sliders for each module's bending (``by='bending'``, about 0, within the bending limit
    [1/m]) or for each of the nine sliders (``'slider'``, from home, within the travel [m]); returns their
    names, in the order of the robot's bending coordinates or sliders."""
    if by == "bending":
        kmax = np.radians(robot.limits.max_bending_deg) / np.array(robot.lengths)
        specs = [(f"CKM{i + 1} kappa_{a} [1/m]", -k, k, 0.01, 0.0) for i, k in enumerate(kmax) for a in "xy"]
    else:
        s = robot.sliders
        specs = [
            (f"slider {k + 1} [m]", lo, hi, 1e-4, home)
            for k, (lo, hi, home) in enumerate(zip(s.lower, s.upper, s.home, strict=True))
        ]
    for name, lo, hi, step, start in specs:
        meshcat.AddSlider(name, lo, hi, step, start)
    return [name for name, *_ in specs]


def run_show(
    robot: RobotParams, mode: str, duration: float | None, record: str | None, port: int | None = None
) -> dict:
    """Serves Meshcat on localhost; returns what was shown. Runs until Ctrl-C unless ``duration`` [s]."""
    meshcat = new_meshcat(True, port=port)
    print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr, flush=True)
    builder = DiagramBuilder()
    add_sim_station(builder, robot, PlantParams(mode=mode), meshcat)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    names = add_sliders(meshcat, robot, "bending" if mode == "kinematic" else "slider")
    command = diagram.GetInputPort("robot.bending_command" if mode == "kinematic" else "robot.slider_command")
    command.FixValue(context, np.array([meshcat.GetSliderValue(n) for n in names]))
    if record:
        meshcat.StartRecording()
    start = time.monotonic()
    try:
        while duration is None or context.get_time() < duration:
            values = np.array([meshcat.GetSliderValue(n) for n in names])
            command.FixValue(context, values)
            simulator.AdvanceTo(context.get_time() + 0.05)
            if duration is None:
                time.sleep(max(0.0, context.get_time() - (time.monotonic() - start)))
    except KeyboardInterrupt:
        pass
    finally:
        if record:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            Path(record).parent.mkdir(parents=True, exist_ok=True)
            Path(record).write_text(meshcat.StaticHtml())
    tip = diagram.GetOutputPort("truth.X_WT").Eval(context).translation()
    return {
        "mode": mode,
        "simulated_s": context.get_time(),
        "tip_position": tip.tolist(),
        "recording": record,
    }
