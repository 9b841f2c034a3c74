"""The eye-in-hand experiment's scene: a wall with a NEMA 1-15 receptacle, the plug (in the socket or in the
jaws), the gripper's jaws on the tip, and the physics between them.

- The plug is a free body; its blades and the receptacle's slots collide (``ckm_drake.socket_plug``), and
  ``PlugRetention`` gives the receptacle's axial hold on the blades, applied as the damping of a distance
  constraint along the socket's axis (implicit in SAP, so it does not chatter).
- The grasp is a ball constraint between the tip and the plug at the grasp point, switched on and off by
  the runner from the ``PneumaticGripper``'s ``grasp`` output (only SAP honours a constraint's active
  status), with the pads' rubber as a torsional spring about it (``GripPads``, on with the same output).
  Not finger bodies with contact: the jaws' contact would need sub-millimetre geometry stepped at well
  under the plant's 2 ms; what a closing can grasp is decided by the gripper's capture region instead, and
  inside it the jaws centre the plug as real parallel jaws do (the ball pulls it to the jaws' grasp point,
  the pads turn it square, through the socket's contacts when the plug is still in it). Not a weld: a
  rigid grip on a plug whose blades are in their slots turns every twist of the soft robot into a moment
  that binds the blades (probed: 3-4 N of friction against the push); padded jaws give.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import DistanceConstraintParams, ExternallyAppliedSpatialForceMultiplexer
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from ckm_drake.plant import CkmPlant
from ckm_drake.socket_plug import (
    BLADE_LENGTH,
    SocketLook,
    SocketParams,
    installation_parts,
    plug_parts,
    register_parts,
)
from systems.grip_pads import GripPads
from systems.plug_retention import PlugRetention
from systems.pneumatic_gripper import GripperParams, PneumaticGripper

ANCHOR = 1.0
"""How far behind the wall, on the socket's axis, the receptacle's hold pulls from [m]: far enough that the
plug's few millimetres of play do not turn its line."""
R_PH = RotationMatrix(np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
"""The jaws' frame in the plug's when held: approach (+z) into the plug's face (-z_P), x = -y_P; the jaws
close along y = -x_P, across the plug's width, beside the camera's view rather than in it."""


def X_PH(params: SocketParams) -> RigidTransform:
    """The plug's grasp frame H: the jaws' pose on the plug, at the middle of its body."""
    return RigidTransform(R_PH, [0.0, 0.0, params.plug_body[2] / 2])


class PlugScene:
    """A station scene (``diagrams.stations.sim.Scene``) with bodies: see the module's docstring.

    Exports ``truth.insertion_depth`` (1, [m]), ``truth.grasp`` (1: the jaws hold the plug),
    ``truth.grasp_error`` (3), ``truth.body_poses`` and the input ``gripper.valve`` (1 closes)."""

    def __init__(self, params: SocketParams, gripper: GripperParams, X_WR: RigidTransform, look: SocketLook,
                 *, retention_force: float, X_GH_held: RigidTransform | None = None):  # fmt: skip
        self.params, self.gripper_params, self.X_WR, self.look = params, gripper, X_WR, look
        self.retention_force = retention_force
        self.X_GH_held = X_GH_held or RigidTransform()
        self.applied_forces = []
        """Forces on the plant's bodies besides the pads' (ExternallyAppliedSpatialForce: a test's push), set
        before the scene is added to the diagram."""
        self.plug = self.grip = self.tip = self.gripper = self.plant = None

    def add_bodies(self, plant) -> None:
        params, look = self.params, self.look
        instance = plant.AddModelInstance("socket_and_plug")
        plate, receptacles = installation_parts(params, look)
        X_WI = self.X_WR @ look.receptacle_poses()[0].inverse()
        wall = plant.AddRigidBody(
            "socket_installation", instance, SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1)
        )
        plant.WeldFrames(plant.world_frame(), wall.body_frame(), X_WI)
        register_parts(plant, wall, plate, params, "socket_")
        for parts in receptacles:
            register_parts(plant, wall, parts, params, "socket_")
        thickness = look.plate_size()[2]
        plant.RegisterVisualGeometry(
            wall,
            RigidTransform([0, 0, -0.004 - thickness - 0.005]),
            Box(0.8, 0.6, 0.01),
            "wall",
            [0.8, 0.8, 0.78, 1],
        )
        bw, bh, bd = params.plug_body
        self.plug = plant.AddRigidBody(
            "plug", instance, SpatialInertia.SolidBoxWithMass(params.plug_mass, bw, bh, bd)
        )
        register_parts(plant, self.plug, plug_parts(params, look), params)
        gripper_frame = plant.GetFrameByName("gripper")
        self.tip = gripper_frame.body()
        self.X_BG = gripper_frame.GetFixedPoseInBodyFrame()
        X_BH = self.X_BG @ self.X_GH_held
        self.grip = plant.AddBallConstraint(
            self.tip, X_BH.translation(), self.plug, X_PH(params).translation()
        )
        self.X_BJ = X_BH  # the pads' frame J on the tip: where they hold the plug's grasp frame
        # The receptacle's hold: a distance constraint from far behind the wall on the socket's axis to the
        # plug's frame, with no stiffness to speak of; its damping is set every control period.
        self.anchor_I = (X_WI.inverse() @ self.X_WR).multiply(np.array([0.0, 0.0, -ANCHOR]))
        self.wall = wall
        self.hold = plant.AddDistanceConstraint(
            wall, self.anchor_I, self.plug, np.zeros(3), ANCHOR, 1e-6, 0.0
        )
        for side in (-1, 1):  # the jaws, open wide of the plug's width, visual only
            plant.RegisterVisualGeometry(
                self.tip,
                self.X_BG @ RigidTransform([0, side * (bw / 2 + 0.004), 0.0]),
                Box(0.014, 0.004, 0.03),
                f"gripper_jaw{side}",
                [0.3, 0.3, 0.32, 1],
            )

    def __call__(self, builder: DiagramBuilder, ckm: CkmPlant) -> None:
        plant = ckm.plant
        self.retention = retention = builder.AddNamedSystem(
            "socket.retention",
            PlugRetention(
                self.plug.index(), self.X_WR, BLADE_LENGTH, self.retention_force, self.params.contact_depth
            ),
        )
        builder.Connect(plant.get_body_poses_output_port(), retention.GetInputPort("body_poses"))
        builder.Connect(
            plant.get_body_spatial_velocities_output_port(), retention.GetInputPort("body_spatial_velocities")
        )
        self.gripper = builder.AddNamedSystem(
            "gripper.jaws",
            PneumaticGripper(
                self.gripper_params, self.tip.index(), self.X_BG, self.plug.index(), X_PH(self.params)
            ),
        )
        builder.Connect(plant.get_body_poses_output_port(), self.gripper.GetInputPort("body_poses"))
        builder.ExportInput(self.gripper.GetInputPort("valve"), "gripper.valve")
        builder.ExportOutput(self.gripper.GetOutputPort("grasp"), "truth.grasp")
        builder.ExportOutput(self.gripper.GetOutputPort("grasp_error"), "truth.grasp_error")
        builder.ExportOutput(retention.GetOutputPort("insertion_depth"), "truth.insertion_depth")
        builder.ExportOutput(plant.get_body_poses_output_port(), "truth.body_poses")
        builder.ExportOutput(retention.GetOutputPort("damping"), "truth.retention_damping")
        pads = builder.AddNamedSystem(
            "gripper.pads",
            GripPads(self.tip.index(), self.X_BJ, self.plug.index(), X_PH(self.params),
                     self.gripper_params.pad_stiffness, self.gripper_params.pad_damping),
        )  # fmt: skip
        builder.Connect(self.gripper.GetOutputPort("grasp"), pads.GetInputPort("grasp"))
        builder.Connect(plant.get_body_poses_output_port(), pads.GetInputPort("body_poses"))
        builder.Connect(
            plant.get_body_spatial_velocities_output_port(), pads.GetInputPort("body_spatial_velocities")
        )
        forces = pads.GetOutputPort("spatial_forces")
        if self.applied_forces:
            mux = builder.AddNamedSystem("scene.applied_forces", ExternallyAppliedSpatialForceMultiplexer(2))
            others = builder.AddNamedSystem(
                "scene.other_forces", ConstantValueSource(AbstractValue.Make(list(self.applied_forces)))
            )
            builder.Connect(forces, mux.get_input_port(0))
            builder.Connect(others.get_output_port(), mux.get_input_port(1))
            forces = mux.get_output_port()
        builder.Connect(forces, plant.get_applied_spatial_force_input_port())
        self.plant = plant

    def set_grasp(self, plant_context, on: bool) -> None:
        """The ball at the grasp point on or off (the pads follow the gripper's ``grasp`` by themselves)."""
        self.plant.SetConstraintActiveStatus(plant_context, self.grip, on)

    def update(self, context) -> None:
        """Between two control periods: the grip on while the jaws hold the plug, and the receptacle's hold
        for the plug's present speed (the runner calls this; a system cannot change the plant's
        parameters)."""
        plant = self.plant
        plant_context = plant.GetMyMutableContextFromRoot(context)
        grasp = bool(
            self.gripper.GetOutputPort("grasp").Eval(self.gripper.GetMyContextFromRoot(context))[0] > 0.5
        )
        if grasp != plant.GetConstraintActiveStatus(plant_context, self.grip):
            self.set_grasp(plant_context, grasp)
        retention_context = self.retention.GetMyContextFromRoot(context)
        damping = self.retention.GetOutputPort("damping").Eval(retention_context)[0]
        X_WP = plant.EvalBodyPoseInWorld(plant_context, self.plug)
        X_WI = plant.EvalBodyPoseInWorld(plant_context, self.wall)
        distance = float(np.linalg.norm(X_WP.translation() - X_WI.multiply(self.anchor_I)))
        plant.SetDistanceConstraintParams(
            plant_context,
            self.hold,
            DistanceConstraintParams(self.wall.index(), self.anchor_I, self.plug.index(), np.zeros(3),
                                     distance, 1e-6, damping),
        )  # fmt: skip
