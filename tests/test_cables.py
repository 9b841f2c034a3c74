"""Cable lengths (eq. 6-10), their inverse, and slider displacements."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ckm_drake.arc import arc_to_bending
from ckm_drake.cables import (
    module_arc_cable_lengths,
    module_bending_from_cables,
    module_cable_lengths,
    robot_cable_lengths,
    slider_displacements,
)
from ckm_drake.params import CkmParams, RobotParams

angles = st.floats(-1.5, 1.5)


def test_paper_eq9_with_eq7_angles():
    m = CkmParams()
    phi, kappa, length = 0.4, 3.0, 0.17
    theta = kappa * length
    phi_c = np.radians([90.0, 210.0, 330.0]) - phi  # eq. 7
    expected = length - theta * m.cable_offset * np.cos(phi_c)  # eq. 9 (reading notes)
    np.testing.assert_allclose(module_arc_cable_lengths(m, phi, kappa, length), expected, atol=1e-15)


@given(angles, angles, st.floats(0.1, 0.25))
def test_mean_is_backbone_length_eq6(tx, ty, length):
    lc = module_cable_lengths(CkmParams(), tx, ty, length)
    assert lc.mean() == pytest.approx(length, abs=1e-15)


@given(angles, angles, st.floats(0.1, 0.25))
def test_round_trip(tx, ty, length):
    m = CkmParams()
    tx2, ty2, l2 = module_bending_from_cables(m, module_cable_lengths(m, tx, ty, length))
    np.testing.assert_allclose([tx2, ty2, l2], [tx, ty, length], atol=1e-12)


def test_cable_on_bending_side_shortens_by_offset_times_angle():
    m = CkmParams()
    # Bending towards cable L1 (at 90 degrees): L1 shortens by d_C * theta, the others lengthen by half.
    tx, ty, length = arc_to_bending(np.pi / 2, 2.0, 0.17)
    lc = module_cable_lengths(m, tx, ty, length)
    theta = 2.0 * 0.17
    assert lc[0] == pytest.approx(0.17 - m.cable_offset * theta)
    assert lc[1] == pytest.approx(0.17 + 0.5 * m.cable_offset * theta)


def test_robot_cables_only_follow_their_own_module():
    p = RobotParams()
    local = np.array([[0.3, 0.1, 0.17], [0.0, 0.0, 0.17], [0.0, 0.0, 0.17]])
    lengths = robot_cable_lengths(p, local)
    np.testing.assert_allclose(lengths[3:], 0.17)
    s = slider_displacements(p, lengths)
    np.testing.assert_allclose(s[3:], 0.0)
    assert s[:3].sum() == pytest.approx(0.0, abs=1e-15)  # pulls and releases balance


def test_cable_length_change_is_derivative_of_path_length():
    """Cable length is the arc length of a curve offset by d_C from the backbone: check by integration."""
    m = CkmParams()
    tx, ty, length = 0.5, -0.2, 0.17
    from ckm_drake.arc import bending_transform

    s = np.linspace(0, 1, 4001)
    beta = np.radians(90.0)
    offset = m.cable_offset * np.array([np.cos(beta), np.sin(beta), 0.0, 0.0])
    X = bending_transform(tx * s, ty * s, length * s)
    pts = (X @ (offset + np.array([0, 0, 0, 1.0])))[:, :3]
    path = np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
    assert path == pytest.approx(module_cable_lengths(m, tx, ty, length)[0], rel=1e-6)
