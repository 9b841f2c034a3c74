"""Visual-servoing math: eq. 30 by hand, exponential convergence, eq. 31 calibration, eq. 32-34."""

import numpy as np
import pytest

from ckm_drake.arc import bending_transform
from ckm_drake.servo import (
    CameraIntrinsics,
    Gain,
    IbvsLaw,
    InteractionChoice,
    ServoError,
    camera_twist_in_base,
    fit_image_to_robot_map,
    interaction_matrix,
)

CAM = CameraIntrinsics(fx=600.0, fy=500.0, cx=320.0, cy=240.0)


def test_interaction_matrix_by_hand_with_fx_ne_fy():
    L = interaction_matrix(CAM, [[420.0, 190.0], [320.0, 240.0]], [2.0, 0.5])
    # point 1: u = 100, v = -50 px from the principal point, Z = 2 m
    expected = [
        [-300, 0, 50, -10, -616.0 - 2 / 3, -60],
        [0, -250, -25, 505, 25 / 3, -250 / 3],
        # point 2 at the principal point, Z = 0.5 m
        [-1200, 0, 0, 0, -600, 0],
        [0, -1000, 0, 500, 0, 0],
    ]
    np.testing.assert_allclose(L, expected, rtol=1e-12, atol=1e-12)


def test_interaction_matrix_matches_a_moving_camera():
    """eq. 26: a static point seen from a camera with twist V moves as dP/dt = -v - w x P."""
    rng = np.random.default_rng(0)
    P = rng.uniform([-0.3, -0.2, 0.5], [0.3, 0.2, 1.5], (5, 3))
    V = np.array([0.1, -0.05, 0.2, 0.3, -0.2, 0.4])
    h = 1e-6
    P_dot = -V[:3] - np.cross(V[3:], P)
    s_dot = (CAM.project(P + h * P_dot) - CAM.project(P - h * P_dot)) / (2 * h)
    L = interaction_matrix(CAM, CAM.project(P), P[:, 2])
    np.testing.assert_allclose(L @ V, s_dot.reshape(-1), rtol=1e-6, atol=1e-5)


def test_point_behind_camera_is_named():
    with pytest.raises(ServoError, match=r"depth Z = -0.1 of point 1"):
        interaction_matrix(CAM, [[0, 0], [1, 1]], [1.0, -0.1])


def _camera_step(X_WC, V, dt):
    """Moves a camera pose by the twist V (in C) for dt, exactly (screw motion)."""
    w, v = V[3:] * dt, V[:3] * dt
    theta = np.linalg.norm(w)
    # exp of the twist: rotation from the bending-style Rodrigues form is not general; use numpy directly
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if theta < 1e-12:
        R, Vm = np.eye(3), np.eye(3)
    else:
        R = np.eye(3) + np.sin(theta) / theta * K + (1 - np.cos(theta)) / theta**2 * K @ K
        Vm = np.eye(3) + (1 - np.cos(theta)) / theta**2 * K + (theta - np.sin(theta)) / theta**3 * K @ K
    step = np.eye(4)
    step[:3, :3], step[:3, 3] = R, Vm @ v
    return X_WC @ step


@pytest.mark.parametrize("choice", [InteractionChoice.CURRENT, InteractionChoice.MEAN])
def test_ibvs_converges_exponentially_at_the_gain(choice):
    lam = 2.0
    law = IbvsLaw(CAM, choice=choice, gain=Gain(lam, lam))
    P_W = np.array([[-0.1, -0.1, 1.0], [0.1, -0.1, 1.0], [0.1, 0.1, 1.0], [-0.1, 0.1, 1.0]])
    goal = np.eye(4)
    s_star = CAM.project(P_W)
    X_WC = np.eye(4)
    X_WC[:3, 3] = [0.03, -0.02, -0.05]
    X_WC[:3, :3] = bending_transform(0.05, -0.03, 1.0)[:3, :3]
    dt, errors, times = 1e-3, [], []
    for k in range(4000):
        X_CW = np.linalg.inv(X_WC)
        P_C = P_W @ X_CW[:3, :3].T + X_CW[:3, 3]
        s = CAM.project(P_C)
        errors.append(np.linalg.norm(s - s_star))
        times.append(k * dt)
        V = law.twist(s, s_star, P_C[:, 2], desired_depths=np.ones(4))
        X_WC = _camera_step(X_WC, V, dt)
    errors = np.array(errors)
    half_time = np.log(2) / lam
    i = int(round(half_time / dt))
    if choice is InteractionChoice.CURRENT:
        # With the current L and true depths the error obeys de/dt = -lambda e exactly.
        assert errors[i] / errors[0] == pytest.approx(0.5, rel=0.01)
        assert errors[2 * i] / errors[0] == pytest.approx(0.25, rel=0.02)
    assert errors[-1] < 2 * errors[0] * np.exp(-lam * times[-1])  # still exponential after 4 s
    np.testing.assert_allclose(X_WC, goal, atol=1e-4)


def test_adaptive_gain_matches_visp_form():
    g = Gain(at_zero=4.0, at_infinity=0.4, slope_at_zero=30.0)
    assert g(0.0) == pytest.approx(4.0)
    assert g(1e6) == pytest.approx(0.4)
    h = 1e-6
    assert (g(h) - g(0.0)) / h == pytest.approx(-30.0, rel=1e-4)


def test_dof_mask_holds_masked_dof_at_zero():
    law = IbvsLaw(CAM, dof_mask=(True, True, True, False, False, True))
    V = law.twist([[400, 300], [200, 100]], [[320, 240], [220, 140]], [1.0, 1.0])
    assert V[3] == 0 and V[4] == 0 and np.any(V[[0, 1, 2, 5]] != 0)
    with pytest.raises(ServoError, match="frees no camera dof"):
        IbvsLaw(CAM, dof_mask=(False,) * 6)


def test_feed_forward_tracks_a_moving_target_without_lag():
    law = IbvsLaw(CAM, gain=Gain(1.0, 1.0))
    L = interaction_matrix(CAM, [[330.0, 250.0]], [1.0])
    rate = np.array([5.0, -3.0])
    V = law.twist([[330.0, 250.0]], [[330.0, 250.0]], [1.0], desired_rates=rate)
    np.testing.assert_allclose(
        L @ V, rate, atol=1e-9
    )  # zero error: the twist moves the point with the target


def test_eye_in_hand_twist_matches_differences_of_a_moving_camera():
    rng = np.random.default_rng(2)
    X_WC = bending_transform(0.3, -0.2, 0.5)
    V_C = rng.normal(size=6)
    h = 1e-6
    Xp, Xm = _camera_step(X_WC, V_C, h), _camera_step(X_WC, -V_C, h)
    p_dot = (Xp[:3, 3] - Xm[:3, 3]) / (2 * h)
    Om = (Xp[:3, :3] - Xm[:3, :3]) / (2 * h) @ X_WC[:3, :3].T
    w = np.array([Om[2, 1], Om[0, 2], Om[1, 0]])
    V_cam = camera_twist_in_base(V_C, X_WC, "camera")
    np.testing.assert_allclose(V_cam, np.concatenate([p_dot, w]), atol=1e-6)
    # eq. 34, [[R, [r]x R], [0, R]]: v_O = R v + r x (R w) = p_dot - w x r, the velocity of the point of the
    # camera's rigid body that passes through W's origin (the spatial twist).
    V_origin = camera_twist_in_base(V_C, X_WC, "base_origin")
    np.testing.assert_allclose(V_origin[:3], p_dot - np.cross(w, X_WC[:3, 3]), atol=1e-6)


def test_image_to_robot_calibration():
    rng = np.random.default_rng(4)
    R = np.array([[0.0, -1.1e-3], [-0.9e-3, 0.0]])
    T = np.array([0.2, -0.1])
    pixels = rng.uniform(0, 640, (12, 2))
    robot = pixels @ R.T + T
    fit = fit_image_to_robot_map(pixels, robot)
    np.testing.assert_allclose(fit.R, R, atol=1e-12)
    np.testing.assert_allclose(fit.T, T, atol=1e-12)
    assert fit.residual_rms < 1e-12
    noisy = fit_image_to_robot_map(pixels, robot + rng.normal(scale=1e-3, size=robot.shape))
    assert 3e-4 < noisy.residual_rms < 3e-3
    np.testing.assert_allclose(fit.pixel_velocity(fit.velocity([3.0, -2.0])), [3.0, -2.0])
    with pytest.raises(ServoError, match="non-collinear"):
        fit_image_to_robot_map([[0, 0], [1, 1], [2, 2]], [[0, 0], [1, 1], [2, 2]])
