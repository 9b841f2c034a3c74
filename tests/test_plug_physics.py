"""The plug experiment's physics: the receptacle holds the blades with its retention force (no more, no
less, both ways, without chatter), and the gripper grasps only what is inside its capture, after its delay."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForce
from pydrake.multibody.tree import FixedOffsetFrame, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.plant import CkmPlant, plant_config
from ckm_drake.socket_plug import BLADE_LENGTH, SocketLook, SocketParams
from diagrams.experiments.plug.scene import X_PH, PlugScene
from systems.pneumatic_gripper import GripperParams

X_WR = RigidTransform(RollPitchYaw(np.radians([90.0, 0.0, -90.0])), [0.4, 0.0, 0.5])  # facing -x, +y up
PARAMS = SocketParams()


class Rig:
    """The scene on its own: the wall socket, the plug, and a fixed 'hand' carrying the gripper frame at
    ``X_WG``; ``push`` [N] along the socket's axis on the plug (positive: out of the socket) and ``torque``
    [N m, in W] on it."""

    def __init__(self, push=0.0, retention=3.0, X_WG=None, gravity=True, torque=(0.0, 0.0, 0.0)):
        X_WG = X_WG or RigidTransform([0.2, 0.0, 0.5])
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(plant_config(2e-3), builder)  # the robot's plant's
        if not gravity:
            plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        hand = plant.AddRigidBody("hand", SpatialInertia.SolidBoxWithMass(0.1, 0.02, 0.02, 0.02))
        plant.WeldFrames(plant.world_frame(), hand.body_frame(), X_WG)
        plant.AddFrame(FixedOffsetFrame("gripper", hand.body_frame(), RigidTransform()))
        self.scene = PlugScene(PARAMS, GripperParams(), X_WR, SocketLook(), retention_force=retention)
        self.scene.add_bodies(plant)
        plant.Finalize()
        force = ExternallyAppliedSpatialForce()
        force.body_index = self.scene.plug.index()
        force.F_Bq_W = SpatialForce(np.asarray(torque, float), push * X_WR.rotation().col(2))
        self.scene.applied_forces = [force]
        self.scene(builder, CkmPlant(plant, scene_graph, None, None, [], [], [], 0.0))
        self.diagram = builder.Build()
        self.plant = plant
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.diagram.GetInputPort("gripper.valve").FixValue(self.context, [0.0])
        self.scene.set_grasp(self.plant_context, False)

    def place_plug(self, X_WP: RigidTransform) -> None:
        self.plant.SetFreeBodyPose(self.plant_context, self.scene.plug, X_WP)
        self.scene.update(self.context)

    def advance(self, seconds: float) -> None:
        for _ in range(int(round(seconds / 0.01))):  # the runner's control period
            self.simulator.AdvanceTo(self.context.get_time() + 0.01)
            self.scene.update(self.context)

    def output(self, name: str) -> np.ndarray:
        return self.diagram.GetOutputPort(name).Eval(self.context)


def depth_after(push: float, start_depth: float, seconds: float = 1.0) -> float:
    rig = Rig(push)
    rig.place_plug(X_WR @ RigidTransform([0, 0, BLADE_LENGTH - start_depth]))
    rig.advance(seconds)
    return float(rig.output("truth.insertion_depth")[0])


def test_a_plug_in_the_socket_stays_there_under_gravity():
    assert depth_after(0.0, BLADE_LENGTH - 1e-4, 2.0) == pytest.approx(BLADE_LENGTH, abs=0.3e-3)


def test_the_retention_force_holds_a_weaker_pull_and_gives_to_a_stronger_one():
    assert depth_after(2.0, BLADE_LENGTH - 1e-4) > BLADE_LENGTH - 1e-3  # 2 N < 3 N: held
    assert depth_after(4.0, BLADE_LENGTH - 1e-4) == 0.0  # 4 N > 3 N: pulled out within a second


def test_the_retention_force_resists_insertion_the_same_way():
    assert depth_after(-2.0, 0.008) == pytest.approx(0.008, abs=1e-3)  # 2 N push: stuck half way
    assert depth_after(-4.0, 0.008) > BLADE_LENGTH - 0.5e-3  # 4 N: seated


def test_the_blades_go_through_the_face_unheld_and_the_contacts_behind_it_grip_them():
    """The hold is zero while the blade tips are in the face (``contact_depth``), then ramps to the full
    force over 2 mm; a plug only in the face comes out under 0.5 N, one at the contacts does not."""
    from pydrake.multibody.tree import BodyIndex

    from systems.plug_retention import PlugRetention

    retention = PlugRetention(BodyIndex(1), RigidTransform(), BLADE_LENGTH, 3.0, contact_depth=4e-3)
    for depth, hold in ((0.0, 0.0), (1e-3, 0.0), (3.9e-3, 0.0), (4.5e-3, 0.75), (5e-3, 1.5), (9e-3, 3.0)):
        assert retention.hold(depth) == pytest.approx(hold), depth
    assert depth_after(0.5, 0.002) == 0.0
    assert depth_after(0.5, 0.008) == pytest.approx(0.008, abs=0.3e-3)


def test_the_gripper_grasps_only_inside_its_capture_and_after_its_delay():
    X_WG = RigidTransform([0.2, 0.0, 0.5])
    cases = (
        ([0.002, 0.0, 0.0], 1.0),
        ([0.0, 0.0, 0.005], 1.0),
        ([0.0, 0.0, -0.005], 1.0),  # a little deep in the jaws: held
        ([0.006, 0.0, 0.0], 0.0),
        ([0.0, 0.0, 0.008], 0.0),  # short of the pads by more than the axial capture (6 mm)
        ([0.0, 0.0, -0.008], 0.0),  # as far too deep
    )
    for offset, expected in cases:
        rig = Rig(X_WG=X_WG, gravity=False)  # the plug floats where it is put while the jaws close
        rig.place_plug(X_WG @ RigidTransform(offset) @ X_PH(PARAMS).inverse())
        rig.diagram.GetInputPort("gripper.valve").FixValue(rig.context, [1.0])
        rig.advance(0.1)
        assert rig.output("truth.grasp")[0] == 0.0  # the jaws are still closing (0.15 s)
        rig.advance(0.2)
        assert rig.output("truth.grasp")[0] == expected, offset
        assert rig.output("truth.grasp_error")[0] == pytest.approx(np.hypot(*offset[:2]), abs=1e-4)
        assert rig.output("truth.grasp_error")[1] == pytest.approx(abs(offset[2]), abs=1e-4)
    turned = Rig(X_WG=X_WG, gravity=False)
    turned.place_plug(
        X_WG @ RigidTransform(RollPitchYaw(0, 0, np.radians(12)), [0, 0, 0]) @ X_PH(PARAMS).inverse()
    )
    turned.diagram.GetInputPort("gripper.valve").FixValue(turned.context, [1.0])
    turned.advance(0.3)
    assert turned.output("truth.grasp")[0] == 0.0  # 12 degrees off: more than the jaws square (8)


def test_a_grasped_plug_rides_with_the_jaws_and_drops_when_they_open():
    X_WG = RigidTransform([0.2, 0.0, 0.5])
    rig = Rig(X_WG=X_WG)
    rig.scene.gripper.start_closed(rig.scene.gripper.GetMyMutableContextFromRoot(rig.context))
    rig.place_plug(X_WG @ RigidTransform([0.002, 0.0, 0.0]) @ X_PH(PARAMS).inverse())  # the grip goes on
    rig.diagram.GetInputPort("gripper.valve").FixValue(rig.context, [1.0])
    rig.advance(1.0)
    X_WP = rig.plant.EvalBodyPoseInWorld(rig.plant_context, rig.scene.plug)
    assert (X_WP @ X_PH(PARAMS)).translation() == pytest.approx(X_WG.translation(), abs=2e-4)  # centred
    rig.diagram.GetInputPort("gripper.valve").FixValue(rig.context, [0.0])
    rig.advance(0.5)
    X_WP = rig.plant.EvalBodyPoseInWorld(rig.plant_context, rig.scene.plug)
    assert X_WP.translation()[2] < 0.5 - 0.3  # fell: g t^2 / 2 = 0.6 m in 0.35 s... at least 0.3 m


def test_the_pads_give_to_a_moment_as_a_torsional_spring_and_hold_the_grasp_point():
    """A held plug under a steady moment tau turns by tau / k about its grasp point (the pads' stiffness
    k), and back when the moment goes; the grasp point stays between the jaws."""
    X_WG = RigidTransform([0.2, 0.0, 0.5])
    k = GripperParams().pad_stiffness
    for tau in (np.array([0.02, 0.0, 0.0]), np.array([0.0, 0.0, -0.01])):
        rig = Rig(X_WG=X_WG, gravity=False, torque=tau)
        rig.scene.gripper.start_closed(rig.scene.gripper.GetMyMutableContextFromRoot(rig.context))
        rig.place_plug(X_WG @ X_PH(PARAMS).inverse())
        rig.diagram.GetInputPort("gripper.valve").FixValue(rig.context, [1.0])
        rig.advance(0.5)
        X_WH = rig.plant.EvalBodyPoseInWorld(rig.plant_context, rig.scene.plug) @ X_PH(PARAMS)
        turn = (X_WH.rotation() @ X_WG.rotation().inverse()).ToAngleAxis()
        assert turn.angle() == pytest.approx(np.linalg.norm(tau) / k, rel=0.03)
        assert turn.axis() == pytest.approx(tau / np.linalg.norm(tau), abs=0.01)
        assert X_WH.translation() == pytest.approx(X_WG.translation(), abs=1e-4)


def test_insertion_depth_counts_only_blades_in_their_slots():
    """Depth is the blade length less the plug's height off the face, near the socket's axis only: a
    plug dropped below the socket, however low its frame's z, is not in it."""
    from pydrake.multibody.math import SpatialVelocity
    from pydrake.multibody.tree import BodyIndex

    from ckm_drake.socket_plug import BLADE_LENGTH
    from systems.plug_retention import PlugRetention

    retention = PlugRetention(BodyIndex(1), RigidTransform(), BLADE_LENGTH, 3.0)
    context = retention.CreateDefaultContext()
    retention.GetInputPort("body_spatial_velocities").FixValue(
        context, AbstractValue.Make([SpatialVelocity.Zero()] * 2)
    )

    def depth(xyz) -> float:
        retention.GetInputPort("body_poses").FixValue(
            context, AbstractValue.Make([RigidTransform(), RigidTransform(xyz)])
        )
        return float(retention.GetOutputPort("insertion_depth").Eval(context)[0])

    assert depth([0, 0, BLADE_LENGTH]) == 0.0  # tips on the face
    assert depth([0.001, 0, 0.006]) == pytest.approx(BLADE_LENGTH - 0.006)
    assert depth([0, 0, -0.05]) == pytest.approx(BLADE_LENGTH)  # at most fully in
    assert depth([0, -0.3, -0.05]) == 0.0  # fallen below the socket
