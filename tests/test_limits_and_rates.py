"""Limits (Table 2, spring travel), resolved rates (eq. 23-24) and whole-robot IK."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ckm_drake.arc import UnreachableError
from ckm_drake.kinematics import Coordinates, forward_kinematics, tool_jacobian
from ckm_drake.limits import LimitError, Limits, validate_config
from ckm_drake.params import PAPER_START_Q, RobotParams
from ckm_drake.resolved_rates import (
    ResolvedRateConfig,
    ResolvedRates,
    Task,
    damped_pseudoinverse,
    inverse_kinematics,
)
from diagrams.experiments.velocity.simulation import run_velocity_kinematics


def test_bending_over_90_degrees_is_rejected(params):
    q = np.array([0.0, np.radians(95) / 0.17, 0.17] + [0, 0, 0.17] * 2)
    with pytest.raises(LimitError, match=r"module 1 bending angle theta = 95.000 deg; allowed: \[0, 90.0\]"):
        validate_config(params, q)


def test_spring_travel_is_rejected(params):
    # 60 degrees with d_C = 20 mm changes a cable by about 21 mm > 20 mm.
    q = np.array([np.pi / 2, np.radians(60) / 0.17, 0.17] + [0, 0, 0.17] * 2)
    with pytest.raises(LimitError, match="cable L1 shortening"):
        validate_config(params, q)


def test_limit_gradients_match_differences(params):
    lim = Limits(params, Coordinates.ARC)
    q = PAPER_START_Q + np.array([0.1, 0.2, 0.001, 0.3, 0.1, -0.002, 0.2, 0.3, 0.003])
    from conftest import central_difference

    np.testing.assert_allclose(lim.gradients(q), central_difference(lim.flat_values, q), atol=1e-7)


def test_pseudoinverse_is_eq24_and_a_right_inverse():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(5, 9))
    w = rng.uniform(0.5, 2.0, 9)
    Jp = damped_pseudoinverse(J, w)
    W_inv = np.diag(1 / w)
    np.testing.assert_allclose(Jp, W_inv @ J.T @ np.linalg.inv(J @ W_inv @ J.T), atol=1e-12)
    np.testing.assert_allclose(J @ Jp, np.eye(5), atol=1e-12)


@given(st.lists(st.floats(-1, 1), min_size=6, max_size=6))
def test_null_space_term_does_not_move_the_task(eps):
    p = RobotParams()
    rr = ResolvedRates(
        p, Coordinates.BENDING, ResolvedRateConfig(task=Task.PAPER, weights=[1, 2, 1, 2, 3, 1])
    )
    u = np.array([2.0, -1.0, 1.0, 1.5, -0.5, 0.5])
    _, J = rr.jacobian(u)
    x_dot = np.array([0.01, -0.02, 0.0, 0.1, 0.0])
    q1, *_ = rr.rates(J, x_dot)
    q2, *_ = rr.rates(J, x_dot, secondary=np.array(eps))
    np.testing.assert_allclose(J @ q1, x_dot, atol=1e-9)
    np.testing.assert_allclose(J @ q2, x_dot, atol=1e-9)


def test_damping_bounds_rates_at_singularity(params):
    rr = ResolvedRates(params, Coordinates.BENDING, ResolvedRateConfig(task=Task.GEOMETRIC))
    _, J = rr.jacobian(np.zeros(6))  # straight: no rotation about z, so J is rank 5
    q_dot, damping, sigma_min = rr.rates(J, np.array([0, 0, 0, 0, 0, 1.0]))
    assert sigma_min < 1e-12 and damping > 0
    assert np.all(np.isfinite(q_dot)) and np.linalg.norm(q_dot) < 1e-6


def test_bending_gradients_and_line_values_match_the_general_forms(params):
    """The bending coordinates' fast paths: the gradients against central differences, and the limits'
    polynomial along a line (used by every step's feasible fraction) against their values on it."""
    lim = Limits(params, Coordinates.BENDING)
    rng = np.random.default_rng(4)
    from conftest import central_difference

    for _ in range(5):
        q, dq = rng.normal(size=6) * 3, rng.normal(size=6) * 2
        np.testing.assert_allclose(lim.gradients(q), central_difference(lim.flat_values, q), atol=1e-7)
        c0, c1, c2 = lim.along(q, dq)
        for s in (0.0, 0.3, 1.0, 2.5):
            np.testing.assert_allclose(c0 + s * (c1 + s * c2), lim.flat_values(q + s * dq), atol=1e-12)
    assert Limits(params, Coordinates.ARC).along(PAPER_START_Q, PAPER_START_Q) is None


def test_step_that_would_leave_limits_slides_along_them(params):
    rr = ResolvedRates(params, Coordinates.BENDING, ResolvedRateConfig(task=Task.POSITION))
    kmax = np.radians(45) / 0.17
    u = np.array([kmax, 0, 0, 0, 0, 0])  # cable travel of module 1 nearly reached (45 deg ~ 15.7 mm)
    v = np.array([0.5, 0.0, -0.2])
    step = rr.step(u, v, 0.2)
    assert rr.limits.is_feasible(step.q_next, tol=1e-12)
    assert step.saturated and step.active_limits  # held on a named limit, not merely scaled
    p0 = forward_kinematics(params, u, Coordinates.BENDING)[:3, 3]
    p1 = forward_kinematics(params, step.q_next, Coordinates.BENDING)[:3, 3]
    assert np.linalg.norm(p1 - p0) > 1e-3 and (p1 - p0) @ v > 0  # the robot moved, towards the command
    free = rr.step(u, v, 1e-4)  # a short step stays inside: exactly the resolved rate, not saturated
    assert not free.saturated and not free.active_limits
    _, J = rr.jacobian(u)
    np.testing.assert_allclose(J @ (free.q_next - u) / 1e-4, v, atol=1e-6)


def test_ik_round_trip(params):
    rng = np.random.default_rng(3)
    for _ in range(5):
        u = rng.uniform(-2.5, 2.5, 6)
        target = forward_kinematics(params, u, Coordinates.BENDING)[:3, 3]
        u2 = inverse_kinematics(params, target)
        np.testing.assert_allclose(
            forward_kinematics(params, u2, Coordinates.BENDING)[:3, 3], target, atol=1e-6
        )
        assert Limits(params, Coordinates.BENDING).is_feasible(u2)


def test_ik_with_tool_axis(params):
    u = np.array([1.0, 2.0, -1.0, 0.5, 2.0, -2.0])
    X = forward_kinematics(params, u, Coordinates.BENDING)
    u2 = inverse_kinematics(params, X[:3, 3], tool_axis_target=X[:3, 2])
    X2 = forward_kinematics(params, u2, Coordinates.BENDING)
    np.testing.assert_allclose(X2[:3, 3], X[:3, 3], atol=1e-6)
    np.testing.assert_allclose(X2[:3, 2], X[:3, 2], atol=1e-5)


def test_ik_unreachable_raises(params):
    with pytest.raises(UnreachableError, match="closest residual"):
        inverse_kinematics(params, [0.6, 0.6, 0.2], restarts=2, max_iterations=100)


def test_velocity_kinematics_tracks_the_paper_y_run(params):
    run = run_velocity_kinematics(params, "+y", mode="fixed_length", duration=1.0, dt=2e-3)
    assert np.abs(run.errors).max() < 1e-5  # 20 mm/s along y for 1 s
    assert run.positions[-1, 1] - run.positions[0, 1] == pytest.approx(0.020, abs=1e-5)


def test_paper_form_integrates_open_loop(params):
    run = run_velocity_kinematics(params, "+y", mode="paper", duration=0.5, dt=2e-3)
    assert np.abs(run.errors).max() < 1e-4


def test_geometric_rates_reproduce_twist(params):
    rr = ResolvedRates(params, Coordinates.ARC, ResolvedRateConfig(task=Task.GEOMETRIC))
    q = PAPER_START_Q
    _, J = tool_jacobian(params, q, Coordinates.ARC)
    twist = np.array([0.01, 0.0, -0.005, 0.02, -0.01, 0.0])
    q_dot, *_ = rr.rates(J, twist)
    np.testing.assert_allclose(J @ q_dot, twist, atol=1e-9)


def _long_travel_robot() -> RobotParams:
    """Springs with 60 mm of travel: the 90-degree bending disc, not the cables, is what binds."""
    from ckm_drake.params import validate_robot_params

    p = RobotParams()
    p.limits.spring_travel = 0.06
    validate_robot_params(p)
    return p


def test_the_limits_along_a_step_are_their_values_on_it_with_the_bending_disc_binding():
    p = _long_travel_robot()
    lim = Limits(p, Coordinates.BENDING)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, dq = rng.uniform(-6, 6, 6), rng.uniform(-8, 8, 6)
        c0, c1, c2 = lim.along(q, dq)
        for s in (0.0, 0.3, 1.0):
            np.testing.assert_allclose(c0 + s * (c1 + s * c2), lim.flat_values(q + s * dq), atol=1e-12)
    theta = np.linalg.norm(np.array([5.0, 5.0]) * 0.17)
    assert lim.flat_values(np.array([5.0, 5.0, 0, 0, 0, 0]))[0] == pytest.approx(theta**2 - (np.pi / 2) ** 2)


def test_steps_stop_on_the_bending_disc_of_a_robot_with_long_spring_travel():
    p = _long_travel_robot()
    rr = ResolvedRates(p, Coordinates.BENDING, ResolvedRateConfig(task=Task.POSITION))
    u = np.array([3.0, 1.0, -3.0, -1.0, 3.0, 1.0])
    saturated, names = 0, set()
    for _ in range(600):  # the tip held, the null space pulled to ever more bending: the disc stops it
        step = rr.step(u, np.zeros(3), 0.01, secondary=2.0 * u)
        u, saturated = step.q_next, saturated + step.saturated
        names |= set(step.active_limits)
        assert rr.limits.is_feasible(u, tol=1e-9)
    theta = [np.linalg.norm(u[2 * i : 2 * i + 2]) * 0.17 for i in range(3)]
    assert max(theta) <= np.pi / 2 + 1e-9
    assert max(theta) == pytest.approx(np.pi / 2, rel=0.01) and saturated > 0  # it reached the disc ...
    assert any("bending angle" in n for n in names)  # ... and held on it, not on a cable


def test_a_module_on_the_bending_disc_slides_round_it_without_leaving_it():
    """Pulled outwards and round, a module on the 90-degree disc stays on it (to 0.1 %) and never outside,
    while it turns round it."""
    p = _long_travel_robot()
    rr = ResolvedRates(p, Coordinates.BENDING, ResolvedRateConfig(task=Task.POSITION))
    u = np.array([np.pi / 2 / 0.17, 0.0, 1.0, 0.5, -1.0, 0.5])
    for _ in range(200):
        a = u[:2]
        pull = np.zeros(6)
        pull[:2] = 2.0 * a + 20.0 * np.array([-a[1], a[0]])  # outwards, and ten times as much round
        u = rr.step(u, np.zeros(3), 0.01, secondary=pull).q_next
        theta = np.linalg.norm(u[:2]) * 0.17
        assert np.pi / 2 * (1 - 1e-3) <= theta <= np.pi / 2 + 1e-9
    assert np.degrees(np.arctan2(u[1], u[0])) > 2.0  # it slid round the disc, held on it
