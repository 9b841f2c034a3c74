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
    if mode == "kinematic":
        names = [f"CKM{i + 1} kappa_{a} [1/m]" for i in range(robot.num_modules) for a in "xy"]
        kmax = np.radians(robot.limits.max_bending_deg) / np.array(robot.lengths)
        for name, k in zip(names, np.repeat(kmax, 2), strict=True):
            meshcat.AddSlider(name, -k, k, 0.01, 0.0)
        command = diagram.GetInputPort("robot.bending_command")
    else:
        sliders = robot.sliders
        names = [f"slider {k + 1} [m]" for k in range(9)]
        for name, lo, hi, home in zip(names, sliders.lower, sliders.upper, sliders.home, strict=True):
            meshcat.AddSlider(name, lo, hi, 1e-4, home)
        command = diagram.GetInputPort("robot.slider_command")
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
