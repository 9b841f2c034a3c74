"""The hardware station: the Teensy link and a real camera behind the simulated station's port names.

Ports (the same as ``diagrams/stations/sim.py``'s; a test compares them): input ``robot.slider_command``
(9 set-points [m]), ``gripper.valve`` (1: the air valve on, the jaws close; on the set-point frame) and
the optional ``robot.held_mass`` (what the jaws hold [kg], for the estimate);
outputs ``robot.slider_status`` (9 measured positions [m]), ``robot.estimated_bending``
(6 [1/m], from the sliders by the robot's static equilibrium, ``estimate``), ``robot.X_WT`` (its tip
pose), and
``camera0.rgb_image`` / ``camera0.image_time`` (and ``camera0.depth_image`` where the camera has depth),
and the optional input ``camera0.enabled`` (0: no new frame
is taken). Hardware-only health signals are exported under
``hardware.*`` (``hardware.link_ok``, ``hardware.faults``), as the simulation's ground truth is under
``truth.*``.
Run it with ``Simulator.set_target_realtime_rate(1.0)``: the diagram's clock is the wall clock.
"""

from pydrake.systems.framework import DiagramBuilder

from ckm_drake.params import RobotParams
from hardware_interface.teensy_link import TeensyLink
from systems.camera_source import CameraSource
from systems.slider_state_estimator import SliderStateEstimator
from systems.teensy_sink import TeensySink
from systems.teensy_source import TeensySource


def make_hardware_station(
    robot: RobotParams,
    link: TeensyLink,
    camera,
    *,
    period: float = 0.01,
    camera_period: float = 1 / 30,
    estimate: str = "equilibrium",
):
    """Returns (diagram, systems) where systems names the sink and source (for their counters)."""
    builder = DiagramBuilder()
    sink = builder.AddNamedSystem("robot.teensy_sink", TeensySink(link, robot.sliders, period=period))
    source = builder.AddNamedSystem("robot.teensy_source", TeensySource(link, period=period))
    estimator = builder.AddNamedSystem("robot.slider_state_estimator", SliderStateEstimator(robot, estimate))
    builder.Connect(source.GetOutputPort("slider_status"), estimator.GetInputPort("slider_status"))
    builder.ExportInput(sink.GetInputPort("slider_setpoints"), "robot.slider_command")
    builder.ExportInput(sink.GetInputPort("valve"), "gripper.valve")  # 1: air on, the jaws close
    builder.ExportOutput(source.GetOutputPort("slider_status"), "robot.slider_status")
    builder.ExportOutput(estimator.GetOutputPort("estimated_bending"), "robot.estimated_bending")
    builder.ExportOutput(estimator.GetOutputPort("X_WT"), "robot.X_WT")
    builder.ExportInput(estimator.GetInputPort("held_mass"), "robot.held_mass")  # [kg] in the jaws
    cam = None
    if camera is not None:  # none for jogging
        cam = builder.AddNamedSystem("camera0.source", CameraSource(camera, period=camera_period))
        builder.ExportInput(cam.GetInputPort("enabled"), "camera0.enabled")
        builder.ExportOutput(cam.GetOutputPort("rgb_image"), "camera0.rgb_image")
        builder.ExportOutput(cam.GetOutputPort("image_time"), "camera0.image_time")
        if cam.HasOutputPort("depth_image"):
            builder.ExportOutput(cam.GetOutputPort("depth_image"), "camera0.depth_image")
        builder.ExportOutput(cam.GetOutputPort("status"), "hardware.camera_ok")
    builder.ExportOutput(source.GetOutputPort("link_ok"), "hardware.link_ok")
    builder.ExportOutput(source.GetOutputPort("faults"), "hardware.faults")
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram, {"sink": sink, "source": source, "camera": cam}
