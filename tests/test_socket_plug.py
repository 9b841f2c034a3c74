"""The socket and plug geometry mates: blades fit the slots with the set clearance and nothing else, and a
plug pushed along the socket's axis goes in when aligned and is stopped by the face when it is not."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForce, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from ckm_drake.plant import plant_config
from ckm_drake.socket_plug import (
    BLADE_LENGTH,
    BLADE_THICKNESS,
    SocketLook,
    SocketParams,
    plug_parts,
    receptacle_parts,
    register_parts,
)


def socket_and_plug(params: SocketParams, push: float = 0.0, time_step: float = 0.0, lateral: float = 0.0,
                    config: MultibodyPlantConfig | None = None):  # fmt: skip
    """The receptacle fixed at the world origin (frame R = W) and the plug as a free body, pushed along
    -z (into the socket) by ``push`` [N] and along +y (the slots' long axis) by ``lateral`` [N], no gravity;
    the plant as the robot's (``plant_config``) unless ``config`` is given."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(config or plant_config(time_step), builder)
    look = SocketLook()
    register_parts(plant, plant.world_body(), receptacle_parts(params, look), params)
    body = plant.AddRigidBody("plug", SpatialInertia.SolidBoxWithMass(params.plug_mass, *params.plug_body))
    register_parts(plant, body, plug_parts(params, look), params)
    plant.mutable_gravity_field().set_gravity_vector([0, 0, 0])
    plant.Finalize()
    force = ExternallyAppliedSpatialForce()
    force.body_index = body.index()
    force.F_Bq_W = SpatialForce(np.zeros(3), [0, lateral, -push])
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make([force])))
    builder.Connect(source.get_output_port(), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    return diagram, plant, body


def penetrations(params: SocketParams, X_RP: RigidTransform) -> list[str]:
    diagram, plant, body = socket_and_plug(params)
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, body, X_RP)
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    inspector = query.inspector()
    return [
        f"{inspector.GetName(p.id_A)}|{inspector.GetName(p.id_B)}"
        for p in query.ComputePointPairPenetration()
        if p.depth > 1e-6
    ]


def test_fully_in_and_centred_the_blades_touch_nothing():
    X = RigidTransform([0, 0, 1e-4])
    assert penetrations(SocketParams(), X) == []


@pytest.mark.parametrize("clearance", [0.2e-3, 0.35e-3, 0.5e-3])
def test_the_slots_leave_exactly_the_clearance_across_the_blades(clearance):
    params = SocketParams(clearance=clearance)
    inside = 0.9 * clearance
    outside = clearance + 0.2e-3
    assert penetrations(params, RigidTransform([inside, 0, 1e-4])) == []
    hits = penetrations(params, RigidTransform([outside, 0, 1e-4]))
    assert hits and all("plug_blade" in h for h in hits), hits  # the blades, against the slots' edges
    assert any("slot" in h for h in hits), hits


def test_a_turned_plug_does_not_fit():
    # Turned 90 degrees about the axis, the blades lie across the slots.
    X = RigidTransform(RollPitchYaw(0, 0, np.pi / 2), [0, 0, 1e-4])
    assert penetrations(SocketParams(), X)


def push_in(offset_x: float, seconds: float = 0.6, params: SocketParams | None = None, offset_y: float = 0.0,
            lateral: float = 0.0, time_step: float = 1e-3, config=None) -> float:  # fmt: skip
    """Starts the plug aligned but ``offset_x`` across the blades' thickness (and ``offset_y`` along them),
    its blade tips 3 mm out of the face, pushes it with 2 N (and ``lateral`` along +y); returns how deep
    the blades went into the face [m]."""
    params = params or SocketParams()
    diagram, plant, body = socket_and_plug(params, 2.0, time_step, lateral, config)
    simulator = Simulator(diagram)
    plant_context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    start = BLADE_LENGTH + 3e-3
    plant.SetFreeBodyPose(plant_context, body, RigidTransform([offset_x, offset_y, start]))
    simulator.AdvanceTo(seconds)
    z = plant.EvalBodyPoseInWorld(plant_context, body).translation()[2]
    return BLADE_LENGTH - z


def test_an_aligned_plug_pushed_along_the_axis_goes_in():
    assert push_in(0.0) > 0.9 * BLADE_LENGTH


def test_a_plug_off_by_more_than_the_slot_is_stopped_by_the_face():
    # 2.5 mm across: the blade tip lands on the face beside its slot (slot 2.2 mm wide).
    assert push_in(BLADE_THICKNESS + 1.0e-3) < 0.2e-3  # (the contact's compliance: 0.08 mm)


def test_rounded_blade_tips_find_a_slot_that_square_ones_miss():
    """0.7 mm across the blades, past the 0.35 mm clearance but within the default 0.5 mm chamfer's reach:
    square tips stop on the face, the rounded ones ride into the slot. (On SAP's default near-rigid
    threshold the tips sank deep enough that 1.0 mm, beyond the chamfer's reach, went in too.)"""
    square = SocketParams(blade_chamfer=0.0, blade_corner=0.0)
    assert push_in(0.7e-3, params=square) < 1e-3
    assert push_in(0.7e-3) > 0.9 * BLADE_LENGTH


@pytest.mark.parametrize("threshold", [None, 1.0], ids=["robot_plant", "sap_default"])
def test_a_blade_pressed_on_its_slot_s_end_slides_in_on_stiff_contact(threshold):
    """The plug against the slots' ends (its clearance along them taken up) and pushed on along them with
    0.5 N, at the robot's 2 ms step: with the robot's plant it slides in all the way (the walls' friction is
    0.3 x 0.5 N against 2 N); with SAP's default near-rigid threshold the blade corners sink into the
    face's sides and catch where the slot walls' boxes begin (probed: stopped 7.9 mm in, turned 17
    degrees), as three plug-in trials did."""
    config = plant_config(2e-3)
    if threshold is not None:
        config.sap_near_rigid_threshold = threshold  # the robot's plant but for this
    depth = push_in(0.0, 1.0, offset_y=SocketParams().clearance, lateral=0.5, time_step=2e-3, config=config)
    if threshold is None:
        assert depth > 0.99 * BLADE_LENGTH
    else:
        assert depth < 0.6 * BLADE_LENGTH
