"""The Drake model against the constant-curvature formulas and basic physics."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.arc import bending_transform
from ckm_drake.cables import robot_cable_lengths, slider_displacements
from ckm_drake.kinematics import (
    Coordinates,
    arc_to_bending_config,
    forward_kinematics,
    module_base_poses,
    to_local,
)
from ckm_drake.params import PAPER_START_Q, PhysicalParams, RobotParams
from ckm_drake.plant import PlantParams, add_ckm_plant, bending_from_joint_angles, bending_joint_angles
from diagrams.stations.sim import add_sim_station

ROBOT = RobotParams()


def jointed_tip_error_bound(u, robot=ROBOT) -> float:
    """Bound on |tip(universal-joint chain) - tip(constant curvature)| for bending coordinates u.

    Per module of length l, bending theta, with n equal joints halfway between n + 1 plates:
    - the tangent is a staircase of the arc's: its two half-segments at the ends give a first-order
      error kappa h^2 / 8 |t'(0) - t'(theta)| = theta l sin(theta / 2) / (4 n^2) (h = l / n), the n
      interior steps a second-order kappa^2 h^3 / 24 each, theta^2 l / (24 n^2) in all;
    - a universal joint Rx(a) Ry(b) is exp((a, b, ab/2) + O(3)) by Baker-Campbell-Hausdorff: a torsion
      of |ab| / 2 <= theta^2 / (4 n^2) per joint that the arc does not have, theta^2 / (4 n) per module,
      which moves points at most that angle times their distance: l within the module, and D_i, the
      distance from the module's tip to the robot's tip, for everything after it.
    """
    poses = module_base_poses(robot, u, Coordinates.BENDING)
    tip = poses[-1][:3, 3]
    total = 0.0
    for i, module in enumerate(robot.modules):
        n, length = module.num_plates - 1, module.length
        tx, ty = u[2 * i] * length, u[2 * i + 1] * length
        theta = np.hypot(tx, ty)
        end_i = (poses[i] @ bending_transform(tx, ty, length))[:3, 3]
        torsion = theta**2 / (4 * n)
        staircase = theta * length * np.sin(theta / 2) / (4 * n**2) + theta**2 * length / (24 * n**2)
        total += staircase + torsion * (length + np.linalg.norm(tip - end_i))
    return total


def kinematic_tip(u):
    builder = DiagramBuilder()
    ckm = add_ckm_plant(builder, ROBOT, PlantParams(mode="kinematic"))
    plant = ckm.plant
    context = plant.CreateDefaultContext()
    q = np.zeros(plant.num_positions())
    q[ckm.bending_position_indices()] = bending_joint_angles(ROBOT, u).reshape(-1)
    plant.SetPositions(context, q)
    return plant.GetFrameByName("tip").CalcPoseInWorld(context)


def test_joint_angles_round_trip():
    u = np.array([3.0, -1.0, 0.5, 2.0, -4.0, 1.0])
    np.testing.assert_allclose(
        bending_from_joint_angles(ROBOT, bending_joint_angles(ROBOT, u)), u, atol=1e-14
    )


def test_kinematic_mode_within_derived_bound_of_constant_curvature():
    rng = np.random.default_rng(0)
    ratios = []
    for _ in range(40):
        u = rng.uniform(-1, 1, 6) * rng.uniform(0.1, 8.0)
        X = kinematic_tip(u)
        err = np.linalg.norm(X.translation() - forward_kinematics(ROBOT, u, Coordinates.BENDING)[:3, 3])
        ratios.append(err / jointed_tip_error_bound(u))
    assert max(ratios) <= 1.0
    # Every term of the bound is second order in the bending: so is the error.
    u = np.array([3.0, -1.0, 2.0, 2.0, -1.0, 1.0])

    def err(v):
        return np.linalg.norm(
            kinematic_tip(v).translation() - forward_kinematics(ROBOT, v, Coordinates.BENDING)[:3, 3]
        )

    assert err(0.1 * u) / err(u) < 2 * 0.1**2


def test_kinematic_mode_straight_is_exact():
    X = kinematic_tip(np.zeros(6))
    np.testing.assert_allclose(X.translation(), [0, 0, 0.67], atol=1e-15)


def settle(u=None, setpoints=None, duration=2.0, payload_mass=None, **plant_kw):
    builder = DiagramBuilder()
    robot = ROBOT
    if payload_mass is not None:
        robot = dataclasses.replace(ROBOT, physical=PhysicalParams(payload_mass=payload_mass))
    add_sim_station(builder, robot, PlantParams(**plant_kw))
    diagram = builder.Build()
    if setpoints is None:
        setpoints = slider_displacements(
            ROBOT, robot_cable_lengths(ROBOT, to_local(ROBOT, u, Coordinates.BENDING))
        )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("robot.slider_command").FixValue(context, setpoints)
    simulator.AdvanceTo(duration)
    return diagram, context, setpoints


@pytest.mark.parametrize(
    "q_arc",
    [
        PAPER_START_Q,
        np.array([1.0, 2.0, 0.17, 3.0, 3.0, 0.17, 5.0, 1.5, 0.17]),
        np.array([4.0, 1.0, 0.17, 0.5, 1.0, 0.17, 2.0, 4.0, 0.17]),
    ],
)
def test_tendon_mode_without_gravity_settles_at_the_commanded_shape(q_arc):
    """The springs pull against stiff cables: the bending falls short by k_s / (k_s + k_c) ~ 1 %.

    Stated tolerance: each module's bending within 2 % of the command, and the tip within the jointed
    backbone's bound plus that 2 % of bending acting over the distance to the tip.
    """
    u = arc_to_bending_config(ROBOT, q_arc)
    diagram, context, _ = settle(u, gravity=False)
    u_est = diagram.GetOutputPort("truth.bending").Eval(context)
    for i in range(3):
        np.testing.assert_allclose(
            u_est[2 * i : 2 * i + 2],
            u[2 * i : 2 * i + 2],
            atol=0.02 * np.linalg.norm(u[2 * i : 2 * i + 2]) + 1e-3,
        )
    tip = diagram.GetOutputPort("truth.X_WT").Eval(context).translation()
    cc = forward_kinematics(ROBOT, u, Coordinates.BENDING)[:3, 3]
    compliance = sum(0.02 * np.linalg.norm(u[2 * i : 2 * i + 2]) * 0.17 * 0.67 for i in range(3))
    assert np.linalg.norm(tip - cc) < jointed_tip_error_bound(u) + compliance
    state = diagram.GetOutputPort("truth.plant_state").Eval(context)
    assert np.abs(state[len(state) // 2 :]).max() < 1e-3  # settled


def test_gravity_sag_is_reported_and_grows_with_payload():
    u = arc_to_bending_config(ROBOT, PAPER_START_Q)
    tips = {}
    for gravity, payload in ((False, 0.03), (True, 0.03), (True, 0.1)):
        diagram, context, _ = settle(u, gravity=gravity, payload_mass=payload)
        tips[gravity, payload] = diagram.GetOutputPort("truth.X_WT").Eval(context).translation()
    sag = np.linalg.norm(tips[True, 0.03] - tips[False, 0.03])
    heavier = np.linalg.norm(tips[True, 0.1] - tips[False, 0.03])
    print(f"tip sag at the paper's start pose: {sag * 1e3:.1f} mm (30 g), {heavier * 1e3:.1f} mm (100 g)")
    assert 0.010 < sag < 0.060  # a plausible band for a spring-and-cable backbone of 0.67 m
    assert heavier > sag
    assert tips[True, 0.03][2] < tips[False, 0.03][2]  # it sags down


def test_released_cable_goes_slack():
    setpoints = np.zeros(9)
    setpoints[0] = -0.005  # release cable L1 of CKM1 by 5 mm
    diagram, context, _ = settle(setpoints=setpoints, gravity=False)
    sliders = diagram.GetOutputPort("robot.slider_status").Eval(context)
    kp = PlantParams().slider_kp
    tension = kp * (setpoints - sliders)  # the slider servo holds the cable: its force is the tension
    assert abs(tension[0]) < 0.01  # slack: no tension
    assert np.all(tension[3:] > 0.9 * ROBOT.physical.pretension)  # the other modules keep their pretension
    # Decoupled (spring sheaths): the distal modules stay straight to within 1 mrad of bending.
    assert np.all(np.abs(diagram.GetOutputPort("truth.bending").Eval(context)[2:]) * 0.17 < 1e-3)


def test_slider_past_travel_is_stopped_by_its_limit():
    setpoints = np.zeros(9)
    setpoints[2] = 0.08  # far past the 30 mm travel
    diagram, context, _ = settle(setpoints=setpoints, gravity=False, duration=1.0)
    sliders = diagram.GetOutputPort("robot.slider_status").Eval(context)
    assert sliders[2] == pytest.approx(ROBOT.sliders.travel, abs=2e-3)
    state = diagram.GetOutputPort("truth.plant_state").Eval(context)
    assert np.all(np.isfinite(state))
    u_est = diagram.GetOutputPort("truth.bending").Eval(context)
    assert np.degrees(np.hypot(*u_est[:2]) * 0.17) < 90


def test_bad_plant_params():
    with pytest.raises(ValueError, match="mode = 'soft'"):
        add_ckm_plant(DiagramBuilder(), ROBOT, PlantParams(mode="soft"))
