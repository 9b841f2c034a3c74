"""The simulated station: the CKM plant with its adapters, cameras and scene, optionally in Meshcat.

The station's ports are the same as the hardware station's (``diagrams/hardware_station.py``; a test
compares them), so that a controller is wired once and runs against either:

- input ``robot.slider_command``: 9 slider set-points [m] (tendon mode), or ``robot.bending_command``:
  6 bending coordinates [1/m] (kinematic mode, for drawing);
- outputs ``robot.slider_status`` (9 [m]), ``robot.estimated_bending`` (6 [1/m]), ``robot.X_WT`` (tip pose),
  and with a camera ``camera0.rgb_image`` and ``camera0.image_time``.

Simulation-only ground truth is exported under ``truth.*`` (``truth.plant_state``, ``truth.p_WS``: the laser
spot on the screen) and is never wired into a controller.
"""

import numpy as np
from pydrake.geometry import (
    Box,
    GeometryInstance,
    IllustrationProperties,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    PerceptionProperties,
    RenderLabel,
    Rgba,
    Role,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ckm_drake.params import RobotParams
from ckm_drake.plant import CkmPlant, PlantParams, add_ckm_plant
from systems.bending_to_joint_positions import BendingToJointPositions
from systems.ckm_state_reader import CkmStateReader
from systems.laser_spot_projector import LaserSpotProjector
from systems.sim_camera import SimCameraConfig, add_sim_camera
from systems.slider_actuation import SliderActuation


def add_sim_station(
    builder: DiagramBuilder,
    robot: RobotParams | None = None,
    plant_params: PlantParams | None = None,
    meshcat: Meshcat | None = None,
    *,
    camera: SimCameraConfig | None = None,
    screen_height: float | None = None,
    meshcat_publish_period: float | None = None,
) -> CkmPlant:
    """Adds the simulated robot (and, if given, a camera and a screen with the laser spot) to ``builder``
    and exports the station's ports."""
    robot = robot or RobotParams()
    ckm = add_ckm_plant(builder, robot, plant_params)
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
    builder.ExportOutput(reader.GetOutputPort("X_WT"), "robot.X_WT")
    builder.ExportOutput(reader.GetOutputPort("estimated_bending"), "robot.estimated_bending")
    builder.ExportOutput(reader.GetOutputPort("slider_positions"), "robot.slider_status")
    if screen_height is not None:
        _add_screen(scene_graph, screen_height)
        projector = builder.AddNamedSystem(
            "laser.projector", LaserSpotProjector(plant, scene_graph, screen_height)
        )
        builder.Connect(plant.get_body_poses_output_port(), projector.GetInputPort("body_poses"))
        builder.Connect(
            projector.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(projector.source_id)
        )
        builder.ExportOutput(projector.GetOutputPort("p_WS"), "truth.p_WS")
    if camera is not None:
        rgb, stamp = add_sim_camera(builder, plant, scene_graph, camera, "camera0")
        builder.ExportOutput(rgb, "camera0.rgb_image")
        builder.ExportOutput(stamp, "camera0.image_time")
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


def _add_screen(scene_graph, height: float) -> None:
    """A white screen whose top surface is the plane z = height."""
    source = scene_graph.RegisterSource("screen")
    screen = GeometryInstance(RigidTransform([0.0, 0.0, height - 0.001]), Box(0.6, 0.6, 0.002), "screen")
    perception = PerceptionProperties()
    perception.AddProperty("phong", "diffuse", Rgba(0.92, 0.92, 0.92, 1.0))
    perception.AddProperty("label", "id", RenderLabel(1))
    screen.set_perception_properties(perception)
    illustration = IllustrationProperties()
    illustration.AddProperty("phong", "diffuse", Rgba(0.92, 0.92, 0.92, 0.4))
    screen.set_illustration_properties(illustration)
    scene_graph.RegisterAnchoredGeometry(source, screen)
