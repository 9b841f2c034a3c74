"""The gravity-aware estimate: the jointed model's static equilibrium, its exact derivatives, and the Drake
plant settled at the same slider positions (an independent model of the same physics)."""

import dataclasses

import numpy as np
import pytest
from conftest import central_difference

from ckm_drake import equilibrium
from ckm_drake.cables import robot_cable_lengths, slider_displacements
from ckm_drake.kinematics import Coordinates, to_local
from ckm_drake.params import PhysicalParams, RobotParams

ROBOT = RobotParams()
EYE_IN_HAND = dataclasses.replace(ROBOT, physical=PhysicalParams(payload_mass=0.18, payload_offset=0.03))


def potential(model, sliders, q, derivatives=False):
    n = len(model.axis)
    grad, hess = np.empty(n), np.empty((n, n))
    bias = model.cable_bias + np.asarray(sliders) - model.home
    U = equilibrium._energy(*equilibrium._args(model), bias, np.asarray(q, float), grad, hess, derivatives)
    return (U, grad, hess) if derivatives else U


def sliders_for(robot, u):
    return slider_displacements(robot, robot_cable_lengths(robot, to_local(robot, u, Coordinates.BENDING)))


@pytest.mark.parametrize("seed", range(4))
def test_gradient_and_hessian_are_the_potentials_derivatives(seed):
    rng = np.random.default_rng(seed)
    model = equilibrium.static_model(EYE_IN_HAND)
    q = rng.uniform(-0.3, 0.3, len(model.axis))
    sliders = rng.uniform(-0.01, 0.01, 9)
    _, grad, hess = potential(model, sliders, q, True)
    stretch = model.cable_coeffs @ q + model.cable_bias + sliders - model.home
    assert (stretch > 0).any() and (stretch < 0).any()  # taut and slack cables both
    np.testing.assert_allclose(grad, central_difference(lambda x: potential(model, sliders, x), q), atol=1e-6)
    fd_hess = central_difference(lambda x: potential(model, sliders, x, True)[1], q)
    np.testing.assert_allclose(hess, fd_hess, atol=1e-4 * np.abs(hess).max())
    np.testing.assert_array_equal(hess, hess.T)


def test_straight_without_gravity_is_the_zero_of_the_joints():
    model = equilibrium.static_model(ROBOT, gravity=False)
    eq = equilibrium.solve(model, ROBOT.sliders.home)
    np.testing.assert_allclose(eq.q, 0.0, atol=1e-12)
    np.testing.assert_allclose(eq.X_WT[:3, 3], [0, 0, 0.67], atol=1e-12)
    np.testing.assert_allclose(eq.tensions, ROBOT.physical.pretension, rtol=1e-9)


def test_an_equilibrium_balances_every_joint_and_warm_starts_in_few_steps():
    model = equilibrium.static_model(EYE_IN_HAND)
    u = np.array([3.0, 1.0, -2.0, 2.5, 1.5, -1.0])
    cold = equilibrium.solve(model, sliders_for(ROBOT, u))
    assert cold.gradient_norm < 1e-9 and np.all(cold.tensions >= 0)
    warm = equilibrium.solve(model, sliders_for(ROBOT, u * 1.01), q0=cold.q)
    assert warm.iterations <= 4 and warm.gradient_norm < 1e-9


def test_the_drake_plant_settles_where_the_equilibrium_says():
    """The tendon plant (SAP, the same springs, cables and masses) run to rest (8 s) at three slider
    commands with the eye-in-hand tools: the joints agree to 10 urad and the tips to 10 um, where the sag
    itself is tens of millimetres (measured: 1.5 um at 89 mm of sag; after 4 s, still moving, 0.6 mm)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from ckm_drake.plant import PlantParams
    from diagrams.stations.sim import add_sim_station

    model = equilibrium.static_model(EYE_IN_HAND)
    flat = equilibrium.static_model(EYE_IN_HAND, gravity=False)
    for u in (
        np.zeros(6),
        np.array([3.0, 1.0, -2.0, 2.5, 1.5, -1.0]),
        np.array([-1.5, 2.0, 1.0, -3.0, 2.0, 2.0]),
    ):
        sliders = sliders_for(ROBOT, u)
        builder = DiagramBuilder()
        ckm = add_sim_station(builder, EYE_IN_HAND, PlantParams())
        diagram = builder.Build()
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        diagram.GetInputPort("robot.slider_command").FixValue(context, sliders)
        simulator.AdvanceTo(8.0)
        status = diagram.GetOutputPort("robot.slider_status").Eval(context)
        q_plant = diagram.GetOutputPort("truth.plant_state").Eval(context)[ckm.bending_position_indices()]
        tip = diagram.GetOutputPort("truth.X_WT").Eval(context).translation()
        eq = equilibrium.solve(model, status)
        sag = np.linalg.norm(eq.X_WT[:3, 3] - equilibrium.solve(flat, status).X_WT[:3, 3])
        print(f"u {u}: tip {1e3 * np.linalg.norm(eq.X_WT[:3, 3] - tip):.3f} mm off, sag {1e3 * sag:.1f} mm")
        np.testing.assert_allclose(eq.q, q_plant, atol=1e-5)
        assert np.linalg.norm(eq.X_WT[:3, 3] - tip) < 1e-5
        assert sag > 0.01 or not u.any()  # standing straight, gravity only compresses


def test_a_held_mass_is_the_payload_moved_to_the_combined_centre_of_mass():
    """Gravity on one rigid body sees only its mass and first moment: the payload p at z0 with m held at the
    grasp point z1 is the payload p + m at (p z0 + m z1) / (p + m)."""
    robot = RobotParams()
    p, z0 = robot.physical.payload_mass, robot.physical.payload_offset
    z1 = robot.tools.gripper.X_TE()[2, 3]
    m = 0.05
    combined = dataclasses.replace(
        robot.physical, payload_mass=p + m, payload_offset=(p * z0 + m * z1) / (p + m)
    )
    sliders = robot.sliders.home + np.array([4, -2, -2, -3, 1.5, 1.5, 2, -1, -1]) * 1e-3
    held = equilibrium.solve(equilibrium.static_model(robot), sliders, held_mass=m)
    moved = equilibrium.solve(equilibrium.static_model(robot, combined), sliders)
    np.testing.assert_allclose(held.X_WT, moved.X_WT, atol=1e-9)
    free = equilibrium.solve(equilibrium.static_model(robot), sliders)
    assert held.X_WT[2, 3] < free.X_WT[2, 3] - 1e-4  # and it sags
