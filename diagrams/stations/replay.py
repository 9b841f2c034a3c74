"""The replay station: a flight log's slider statuses and camera frames behind the station's port names,
so that an experiment's own ``build`` wires its perception and controller to them (``ckm replay``).

Open loop: the commands go nowhere (the logged robot does not react). Ports: inputs
``robot.slider_command`` (9), ``gripper.valve`` and ``camera0.enabled`` (taken and dropped); outputs
``robot.slider_status`` (the logged statuses), ``robot.estimated_bending`` and ``robot.X_WT`` (from them by
the stations' own ``SliderStateEstimator``), ``camera0.rgb_image``, ``camera0.image_time`` and, where the
log has depth, ``camera0.depth_image``.
"""

import dataclasses

from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

from ckm_drake.params import RobotParams
from systems.logged_camera import LoggedCamera
from systems.logged_signal import LoggedSignal
from systems.slider_state_estimator import SliderStateEstimator


@dataclasses.dataclass
class Replay:
    """What a replay station plays (``diagrams/flight/replay.py`` reads it from a log)."""

    status_times: list
    status_values: list
    status_period: float
    status_unrestricted: bool
    """The statuses changed as an unrestricted update changes a state (the simulated plant's)."""
    frames: list
    """(t, image_time, load) per frame; see ``LoggedCamera``."""
    frame_initial_time: float
    camera_period: float
    depth: bool


def make_replay_station(robot: RobotParams, replay: Replay, estimate: str = "equilibrium"):
    builder = DiagramBuilder()
    status = builder.AddNamedSystem(
        "robot.logged_status",
        LoggedSignal(
            replay.status_times,
            replay.status_values,
            replay.status_period,
            unrestricted=replay.status_unrestricted,
        ),
    )
    estimator = builder.AddNamedSystem("robot.slider_state_estimator", SliderStateEstimator(robot, estimate))
    builder.Connect(status.get_output_port(), estimator.GetInputPort("slider_status"))
    builder.ExportOutput(status.get_output_port(), "robot.slider_status")
    builder.ExportOutput(estimator.GetOutputPort("estimated_bending"), "robot.estimated_bending")
    builder.ExportOutput(estimator.GetOutputPort("X_WT"), "robot.X_WT")
    builder.ExportInput(estimator.GetInputPort("held_mass"), "robot.held_mass")  # [kg] in the jaws
    for name, size in (("robot.slider_command", 9), ("gripper.valve", 1), ("camera0.enabled", 1)):
        dropped = builder.AddNamedSystem(f"{name}.dropped", PassThrough(size))
        builder.ExportInput(dropped.get_input_port(), name)
    camera = builder.AddNamedSystem(
        "camera0.logged", LoggedCamera(replay.frames, replay.frame_initial_time, replay.camera_period)
    )
    builder.ExportOutput(camera.GetOutputPort("rgb_image"), "camera0.rgb_image")
    builder.ExportOutput(camera.GetOutputPort("image_time"), "camera0.image_time")
    if replay.depth:
        builder.ExportOutput(camera.GetOutputPort("depth_image"), "camera0.depth_image")
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram
