"""``ckm jog``: Meshcat sliders move the robot on the hardware (or the emulator) by hand.

Per module bending (``by='bending'``): the sliders' bending coordinates -> the paper's arc parameters -> the
cable mapper that every experiment drives (the sliders' travel and rate limits) -> the Teensy. Per slider
(``by='slider'``): the nine set-points through the same travel and rate limits (``SliderLimiter``).
Meshcat shows the robot as its sliders say (the station's estimate). The robot is enabled for the jog only
and disabled when it ends, also on an error or a signal (``Hardware.armed``).
"""

import sys
import time

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.kinematics import bending_to_arc_config
from ckm_drake.params import RobotParams
from ckm_drake.plant import PlantParams
from diagrams import runner
from diagrams.show import add_sliders
from diagrams.stations.hardware import make_hardware_station
from diagrams.stations.sim import make_sim_station
from systems.slider_limiter import SliderLimiter

PERIOD = 0.01
"""The set-point stream's period [s], as the experiments'."""


def build_jog(robot: RobotParams, link, by: str, meshcat, *, max_rate: float = 0.02):
    """The jog's diagram: the hardware station, its command chain and a view of the estimate in
    ``meshcat``; its input ``command`` takes the sliders' values."""
    builder = DiagramBuilder()
    station, _ = make_hardware_station(robot, link, None, period=PERIOD)
    station = builder.AddNamedSystem("station", station)
    if by == "bending":
        mapper = runner.add_cable_mapper(builder, station, robot, period=PERIOD, max_rate=max_rate)
        builder.ExportInput(mapper.GetInputPort("arc_parameters"), "command")
    else:
        limiter = builder.AddNamedSystem(
            "control.slider_limiter", SliderLimiter(robot.sliders, period=PERIOD, max_rate=max_rate)
        )
        builder.Connect(
            limiter.GetOutputPort("slider_setpoints"), station.GetInputPort("robot.slider_command")
        )
        builder.ExportInput(limiter.GetInputPort("slider_targets"), "command")
    view, _ = make_sim_station(robot, PlantParams(mode="kinematic"), meshcat=meshcat)
    view.set_name("view")
    view = builder.AddSystem(view)
    builder.Connect(
        station.GetOutputPort("robot.estimated_bending"), view.GetInputPort("robot.bending_command")
    )
    builder.ExportOutput(station.GetOutputPort("robot.slider_status"), "slider_status")
    builder.ExportOutput(station.GetOutputPort("robot.X_WT"), "X_WT")
    builder.ExportOutput(station.GetOutputPort("hardware.link_ok"), "hardware.link_ok")
    return builder.Build()


def run_jog(robot: RobotParams, hardware, by: str, meshcat, duration: float | None = None) -> dict:
    """Jogs until ``duration`` [s] of the wall clock (default: until Ctrl-C or a signal); returns where the
    robot was left."""
    sliders = add_sliders(meshcat, robot, by)
    diagram = build_jog(robot, hardware.link, by, meshcat)
    simulator = runner.make_simulator(diagram, on_hardware=True)
    context = simulator.get_mutable_context()
    command = diagram.GetInputPort("command")

    def values() -> np.ndarray:
        v = np.array([meshcat.GetSliderValue(name) for name in sliders])
        return bending_to_arc_config(robot, v) if by == "bending" else v

    command.FixValue(context, values())
    print(f"jogging by {by}: Meshcat at {meshcat.web_url()} (Ctrl-C ends it)", file=sys.stderr, flush=True)
    wall = time.monotonic()
    with hardware.armed():
        while duration is None or context.get_time() < duration:
            command.FixValue(context, values())
            runner.advance(simulator, diagram, context.get_time() + 0.05)
    return {
        "by": by,
        "seconds": time.monotonic() - wall,
        "slider_status_m": diagram.GetOutputPort("slider_status").Eval(context).tolist(),
        "tip_estimate_m": diagram.GetOutputPort("X_WT").Eval(context).translation().tolist(),
        "commanded": [float(meshcat.GetSliderValue(name)) for name in sliders],
    }
