"""The simulated station: the CKM plant with its adapters, optionally drawn in Meshcat.

Exported ports (the hardware station of issue 7 will export the same names):
- tendon mode: input ``robot.slider_command`` (9 set-points [m]); outputs ``robot.slider_status`` (9 [m]),
  ``robot.X_WT`` (tip pose), ``robot.estimated_bending`` (6 [1/m]), ``robot.plant_state``;
- kinematic mode: input ``robot.bending_command`` (6 [1/m]); the same outputs, read from the commanded joints.
"""

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ckm_drake.params import RobotParams
from ckm_drake.plant import CkmPlant, PlantParams, add_ckm_plant
from systems.bending_to_joint_positions import BendingToJointPositions
from systems.ckm_state_reader import CkmStateReader
from systems.slider_actuation import SliderActuation


def add_sim_station(
    builder: DiagramBuilder,
    robot: RobotParams | None = None,
    plant_params: PlantParams | None = None,
    meshcat: Meshcat | None = None,
    export_command: bool = True,
) -> CkmPlant:
    """Adds the simulated robot to ``builder`` and exports its ports under ``robot.*``.

    With ``export_command=False`` the command input stays inside the builder, for a controller built in
    the same diagram to connect to: ``builder.GetMutableSubsystemByName("robot.slider_actuation")``'s
    ``slider_setpoints`` (tendon mode) or ``"robot.bending_to_joints"``'s ``bending`` (kinematic mode).
    """
    robot = robot or RobotParams()
    ckm = add_ckm_plant(builder, robot, plant_params)
    plant: MultibodyPlant = ckm.plant
    reader = builder.AddNamedSystem("robot.state_reader", CkmStateReader(ckm))
    if ckm.mode == "tendon":
        actuation = builder.AddNamedSystem("robot.slider_actuation", SliderActuation(9))
        builder.Connect(
            actuation.GetOutputPort("desired_state"),
            plant.get_desired_state_input_port(plant.GetModelInstanceByName("ckm_sliders")),
        )
        if export_command:
            builder.ExportInput(actuation.GetInputPort("slider_setpoints"), "robot.slider_command")
        builder.Connect(plant.get_state_output_port(), reader.GetInputPort("plant_state"))
        builder.ExportOutput(plant.get_state_output_port(), "robot.plant_state")
    else:
        to_joints = builder.AddNamedSystem("robot.bending_to_joints", BendingToJointPositions(ckm))
        to_pose = builder.AddNamedSystem("robot.position_to_pose", MultibodyPositionToGeometryPose(plant))
        builder.Connect(to_joints.get_output_port(), to_pose.get_input_port())
        builder.Connect(
            to_pose.get_output_port(), ckm.scene_graph.get_source_pose_port(plant.get_source_id())
        )
        zeros = plant.num_velocities()
        mux = builder.AddNamedSystem("robot.state_mux", Multiplexer([plant.num_positions(), zeros]))
        builder.Connect(to_joints.get_output_port(), mux.get_input_port(0))
        zero_v = builder.AddNamedSystem("robot.zero_velocity", ConstantVectorSource(np.zeros(zeros)))
        builder.Connect(zero_v.get_output_port(), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(), reader.GetInputPort("plant_state"))
        if export_command:
            builder.ExportInput(to_joints.GetInputPort("bending"), "robot.bending_command")
        builder.ExportOutput(mux.get_output_port(), "robot.plant_state")
    builder.ExportOutput(reader.GetOutputPort("X_WT"), "robot.X_WT")
    builder.ExportOutput(reader.GetOutputPort("estimated_bending"), "robot.estimated_bending")
    builder.ExportOutput(reader.GetOutputPort("slider_positions"), "robot.slider_status")
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(
            builder, ckm.scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration)
        )
    return ckm
