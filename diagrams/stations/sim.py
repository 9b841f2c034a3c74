"""The simulated station: the CKM plant with its adapters, cameras and scene, optionally in Meshcat.

The station exports what the hardware can measure, under the hardware station's port names
(``diagrams/stations/hardware.py``; a test compares them), so that a controller is wired once:

- input ``robot.slider_command``: 9 slider set-points [m] (tendon mode), or ``robot.bending_command``:
  6 bending coordinates [1/m] (kinematic mode, for drawing);
- outputs ``robot.slider_status`` (9 [m]: the slider joints' positions), ``robot.estimated_bending``
  (6 [1/m]) and ``robot.X_WT`` (tip pose); in kinematic mode the commanded bending and its constant-curvature
  pose, in tendon mode both from the sliders by the same ``SliderStateEstimator`` as on
  the hardware, and with a camera ``camera0.rgb_image`` and ``camera0.image_time`` (and
  ``camera0.depth_image`` when the camera has depth), the optional input ``robot.held_mass`` (tendon mode:
  what the jaws hold [kg], for the estimate), and the optional input ``camera0.enabled`` (0: no
  image is taken, none rendered; the last is held; not on a windowed camera, which has no sampler).
  With camera noise, ``truth.camera0.rendered_rgb_image`` is the image before it (what a flight log stores,
  with the noise's seed: the noise is a function of the seed and the image time).

The plant's truth is exported only under ``truth.*`` (``truth.plant_state``, ``truth.X_WT``,
``truth.bending``, and what the experiment's scene adds, such as ``truth.p_WS``): for metrics and for the
estimate's error, never for a controller.
"""

from collections.abc import Callable

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer, PassThrough
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ckm_drake.kinematics import Coordinates
from ckm_drake.params import RobotParams
from ckm_drake.plant import CkmPlant, PlantParams, add_ckm_plant
from systems.arc_forward_kinematics import ArcForwardKinematics
from systems.bending_to_joint_positions import BendingToJointPositions
from systems.ckm_state_reader import CkmStateReader
from systems.sim_camera import SimCameraConfig, add_sim_camera
from systems.slider_actuation import SliderActuation
from systems.slider_state_estimator import SliderStateEstimator

Scene = Callable[[DiagramBuilder, CkmPlant], object]
"""Adds an experiment's objects (and their ``truth.*`` outputs) to the station being built. A scene with
an ``add_bodies(plant)`` method also adds bodies and constraints before the plant is finalized."""


def add_sim_station(
    builder: DiagramBuilder,
    robot: RobotParams | None = None,
    plant_params: PlantParams | None = None,
    meshcat: Meshcat | None = None,
    *,
    camera: SimCameraConfig | None = None,
    scene: Scene | None = None,
    meshcat_publish_period: float | None = None,
    plant_robot: RobotParams | None = None,
    estimate: str = "equilibrium",
) -> CkmPlant:
    """Adds the simulated robot (and, if given, the experiment's scene and a camera) to ``builder`` and
    exports the station's ports. The plant is built from ``plant_robot`` (the simulated physical robot;
    default ``robot``), the estimate (``estimate``, a ``SliderStateEstimator``'s) from ``robot``, the
    model the controllers use."""
    robot = robot or RobotParams()
    ckm = add_ckm_plant(builder, plant_robot or robot, plant_params, getattr(scene, "add_bodies", None))
    plant: MultibodyPlant = ckm.plant
    scene_graph = ckm.scene_graph
    reader = builder.AddNamedSystem("robot.state_reader", CkmStateReader(ckm))
    if ckm.mode == "tendon":
        actuation = builder.AddNamedSystem("robot.slider_actuation", SliderActuation(9))
        builder.Connect(
            actuation.GetOutputPort("desired_state"),
            plant.get_desired_state_input_port(plant.GetModelInstanceByName("ckm_sliders")),
        )
        builder.ExportInput(actuation.GetInputPort("slider_setpoints"), "robot.slider_command")
        builder.Connect(plant.get_state_output_port(), reader.GetInputPort("plant_state"))
        builder.ExportOutput(plant.get_state_output_port(), "truth.plant_state")
    else:
        to_joints = builder.AddNamedSystem("robot.bending_to_joints", BendingToJointPositions(ckm))
        to_pose = builder.AddNamedSystem("robot.position_to_pose", MultibodyPositionToGeometryPose(plant))
        builder.Connect(to_joints.get_output_port(), to_pose.get_input_port())
        builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
        nv = plant.num_velocities()
        mux = builder.AddNamedSystem("robot.state_mux", Multiplexer([plant.num_positions(), nv]))
        builder.Connect(to_joints.get_output_port(), mux.get_input_port(0))
        zero_v = builder.AddNamedSystem("robot.zero_velocity", ConstantVectorSource(np.zeros(nv)))
        builder.Connect(zero_v.get_output_port(), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(), reader.GetInputPort("plant_state"))
        builder.ExportInput(to_joints.GetInputPort("bending"), "robot.bending_command")
        builder.ExportOutput(mux.get_output_port(), "truth.plant_state")
    builder.ExportOutput(reader.GetOutputPort("X_WT"), "truth.X_WT")
    builder.ExportOutput(reader.GetOutputPort("estimated_bending"), "truth.bending")
    builder.ExportOutput(reader.GetOutputPort("slider_positions"), "robot.slider_status")
    if ckm.mode == "tendon":  # what the robot knows of itself: its sliders, as on the hardware
        estimator = builder.AddNamedSystem(
            "robot.slider_state_estimator", SliderStateEstimator(robot, estimate)
        )
        builder.Connect(reader.GetOutputPort("slider_positions"), estimator.GetInputPort("slider_status"))
        builder.ExportOutput(estimator.GetOutputPort("estimated_bending"), "robot.estimated_bending")
        builder.ExportOutput(estimator.GetOutputPort("X_WT"), "robot.X_WT")
        builder.ExportInput(estimator.GetInputPort("held_mass"), "robot.held_mass")
    else:  # what it knows without sliders: the bending it was commanded, through constant curvature
        estimate = builder.AddNamedSystem(
            "robot.commanded_pose", ArcForwardKinematics(robot, Coordinates.BENDING)
        )
        builder.ConnectInput("robot.bending_command", estimate.GetInputPort("bending"))
        command = builder.AddNamedSystem("robot.commanded_bending", PassThrough(2 * robot.num_modules))
        builder.ConnectInput("robot.bending_command", command.get_input_port())
        builder.ExportOutput(command.get_output_port(), "robot.estimated_bending")
        builder.ExportOutput(estimate.GetOutputPort("X_WT"), "robot.X_WT")
    moving = scene(builder, ckm) if scene is not None else None  # what moves in view, if the scene says
    if camera is not None:
        rgb, stamp, *depth = add_sim_camera(builder, plant, scene_graph, camera, "camera0", moving)
        builder.ExportOutput(rgb, "camera0.rgb_image")
        builder.ExportOutput(stamp, "camera0.image_time")
        if builder.HasSubsystemNamed("camera0.noise"):  # the render before its noise: a log's colour
            taken = "camera0.sampler" if builder.HasSubsystemNamed("camera0.sampler") else "camera0.windowed"
            rendered = builder.GetSubsystemByName(taken).GetOutputPort("rgb_image")
            builder.ExportOutput(rendered, "truth.camera0.rendered_rgb_image")
        if depth:
            builder.ExportOutput(depth[0], "camera0.depth_image")
        if builder.HasSubsystemNamed("camera0.sampler"):  # a windowed camera has none (nor depth)
            enabled = builder.ExportInput(
                builder.GetMutableSubsystemByName("camera0.sampler").GetInputPort("enabled"),
                "camera0.enabled",
            )
            if depth:  # one input gates both streams: no image taken while it is 0
                builder.ConnectInput(
                    enabled, builder.GetMutableSubsystemByName("camera0.depth").GetInputPort("enabled")
                )
    if meshcat is not None:
        params = MeshcatVisualizerParams(role=Role.kIllustration)
        if meshcat_publish_period:
            params.publish_period = meshcat_publish_period
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    return ckm


def make_sim_station(robot: RobotParams | None = None, plant_params: PlantParams | None = None, **kwargs):
    """The station as a Diagram of its own, to add to a larger diagram (returns (diagram, CkmPlant))."""
    builder = DiagramBuilder()
    ckm = add_sim_station(builder, robot, plant_params, **kwargs)
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram, ckm
