"""Three CKMs: eq. 13, plates, analytic Jacobians against central differences, batches."""

import numpy as np
import pytest
from conftest import central_difference, paper_eq11
from hypothesis import example, given
from hypothesis import strategies as st

from ckm_drake.kinematics import (
    Coordinates,
    arc_to_bending_config,
    bending_to_arc_config,
    forward_kinematics,
    module_base_poses,
    paper_jacobian,
    paper_task,
    plate_poses,
    tool_jacobian,
)
from ckm_drake.params import PAPER_START_Q

bend = st.floats(-5.0, 5.0)  # curvature components [1/m]; |theta| up to about 70 degrees
bending_configs = st.lists(bend, min_size=6, max_size=6).map(np.array)
X_TE = np.array([[0, -1, 0, 0.01], [1, 0, 0, -0.02], [0, 0, 1, 0.05], [0, 0, 0, 1.0]])


def test_paper_start_point_table3(params):
    # Table 3's start point, from the paper's eq. 11-13 with d1 = 70 mm, d2 = 90 mm.
    p = forward_kinematics(params, PAPER_START_Q)[:3, 3] * 1000
    np.testing.assert_allclose(p, [279.6, -101.5, 586.8], atol=0.05)


def test_equals_paper_product_of_eq11_and_eq12(params):
    q = np.array([0.3, 2.0, 0.16, 1.2, 4.0, 0.18, 4.0, 1.5, 0.17])
    Td = [np.array([[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, d], [0, 0, 0, 1.0]]) for d in (0.07, 0.09)]
    Ts = [paper_eq11(*q[3 * i : 3 * i + 3]) for i in range(3)]
    expected = Ts[0] @ Td[0] @ Ts[1] @ Td[1] @ Ts[2]
    np.testing.assert_allclose(forward_kinematics(params, q), expected, atol=1e-14)


def test_straight_robot_is_total_length_along_z(params):
    X = forward_kinematics(params, np.zeros(6), Coordinates.BENDING)
    np.testing.assert_allclose(X[:3, 3], [0, 0, 3 * 0.17 + 0.07 + 0.09], atol=1e-15)


@given(bending_configs)
def test_coordinate_round_trip(u):
    from ckm_drake.params import RobotParams

    p = RobotParams()
    np.testing.assert_allclose(arc_to_bending_config(p, bending_to_arc_config(p, u)), u, atol=1e-12)
    X1 = forward_kinematics(p, u, Coordinates.BENDING)
    X2 = forward_kinematics(p, bending_to_arc_config(p, u), Coordinates.ARC)
    np.testing.assert_allclose(X1, X2, atol=1e-13)


def _rotation_rate(params, q, coords, X_TE):
    """Central differences of the rotation: w from (R(q+h) - R(q-h)) R^T / 2h."""
    R0 = forward_kinematics(params, q, coords, X_TE)[:3, :3]

    def f(x):
        return forward_kinematics(params, x, coords, X_TE)[:3, :3]

    dR = central_difference(lambda x: f(x).reshape(-1), q).reshape(3, 3, -1)
    Om = np.einsum("ijc,kj->ikc", dR, R0)
    return np.stack([Om[2, 1], Om[0, 2], Om[1, 0]])


@given(bending_configs)
def test_geometric_jacobian_bending_matches_differences(u):
    from ckm_drake.params import RobotParams

    p = RobotParams()
    X, J = tool_jacobian(p, u, Coordinates.BENDING, X_TE)
    fd_v = central_difference(lambda x: forward_kinematics(p, x, Coordinates.BENDING, X_TE)[:3, 3], u)
    np.testing.assert_allclose(J[:3], fd_v, atol=1e-8)
    np.testing.assert_allclose(J[3:], _rotation_rate(p, u, Coordinates.BENDING, X_TE), atol=1e-7)


@given(bending_configs)
@example(np.array([2.625, -5.0, 1.5, -0.75, 0.0, -5.0]))
def test_jacobians_arc_coordinates_match_differences(u):
    from ckm_drake.params import RobotParams

    p = RobotParams()
    q = bending_to_arc_config(p, u)
    q[1::3] = np.maximum(q[1::3], 0.5)  # keep phi meaningful (kappa > 0) for the difference
    _, J = tool_jacobian(p, q, Coordinates.ARC, X_TE)
    fd_v = central_difference(lambda x: forward_kinematics(p, x, Coordinates.ARC, X_TE)[:3, 3], q)
    np.testing.assert_allclose(J[:3], fd_v, atol=1e-8)
    np.testing.assert_allclose(J[3:], _rotation_rate(p, q, Coordinates.ARC, X_TE), atol=1e-7)
    _, Jp = paper_jacobian(p, q, Coordinates.ARC, X_TE)
    fd_p = central_difference(lambda x: paper_task(forward_kinematics(p, x, Coordinates.ARC, X_TE)), q)
    # The tangent angles are atan2 values: a difference across their +/-pi cut is off by 2 pi / 2h.
    h = 1e-6
    fd_p[3:] = np.angle(np.exp(1j * fd_p[3:] * 2 * h)) / (2 * h)
    # Near the tangent angles' singular direction their rates reach hundreds of rad per unit, and the
    # central difference's truncation error (h^2 times the third derivative) grows with them: a relative
    # bound as well (the example below, found by a random search, is off by 1e-6 relative).
    np.testing.assert_allclose(Jp, fd_p, rtol=1e-5, atol=1e-7)


def test_bending_jacobian_smooth_at_straight_pose(params):
    _, J0 = tool_jacobian(params, np.zeros(6), Coordinates.BENDING)
    _, J1 = tool_jacobian(params, np.full(6, 1e-9), Coordinates.BENDING)
    np.testing.assert_allclose(J0, J1, atol=1e-9)
    assert np.linalg.matrix_rank(J0[[0, 1, 3, 4]]) == 4  # bends in x and y, no singularity


def test_batch_matches_single(params):
    rng = np.random.default_rng(1)
    U = rng.uniform(-4, 4, (5, 7, 6))
    Xb, Jb = tool_jacobian(params, U, Coordinates.BENDING)
    for idx in [(0, 0), (3, 5), (4, 6)]:
        X, J = tool_jacobian(params, U[idx], Coordinates.BENDING)
        np.testing.assert_allclose(Xb[idx], X, atol=1e-15)
        np.testing.assert_allclose(Jb[idx], J, atol=1e-15)
    np.testing.assert_allclose(forward_kinematics(params, U, Coordinates.BENDING), Xb, atol=1e-15)


def test_plates_follow_the_arc(params):
    q = PAPER_START_Q
    plates = plate_poses(params, q)
    bases = module_base_poses(params, q)
    assert plates.shape == (3, 5, 4, 4)
    for i in range(3):
        np.testing.assert_allclose(plates[i, 0], bases[i], atol=1e-14)
    np.testing.assert_allclose(plates[2, -1], forward_kinematics(params, q), atol=1e-14)
    # Consecutive plates of a constant-curvature arc are all the same chord apart.
    chords = np.linalg.norm(np.diff(plates[0, :, :3, 3], axis=0), axis=1)
    np.testing.assert_allclose(chords, chords[0], rtol=1e-12)


@pytest.mark.parametrize(
    "q, message",
    [
        ([np.nan] + [0.0] * 8, "non-finite"),
        ([0, 1.0, -0.17] + [0, 0, 0.17] * 2, "lengths l must be > 0"),
        ([0, -1.0, 0.17] + [0, 0, 0.17] * 2, "kappa must be >= 0"),
        ([0.0] * 8, "must have 9 entries"),
    ],
)
def test_bad_configurations_raise(params, q, message):
    with pytest.raises(ValueError, match=message):
        forward_kinematics(params, q)


def test_laser_ray_point_and_jacobian_match_differences(params):
    from ckm_drake.kinematics import ray_plane_jacobian, ray_plane_point

    u = np.array([2.0, -1.0, -1.5, 0.5, 1.0, 2.0])
    h = 0.85

    def dot(x):
        return ray_plane_point(forward_kinematics(params, x, Coordinates.BENDING, X_TE), h)

    X, J = tool_jacobian(params, u, Coordinates.BENDING, X_TE)
    d, Jd = ray_plane_jacobian(X, J, h)
    assert d[2] == pytest.approx(h)
    np.testing.assert_allclose(d, dot(u), atol=1e-15)
    np.testing.assert_allclose(Jd, central_difference(dot, u), atol=1e-7)
    with pytest.raises(ValueError, match="does not reach the plane"):
        ray_plane_point(forward_kinematics(params, u, Coordinates.BENDING), 0.1)  # the plane is behind
