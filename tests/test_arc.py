"""One CKM: eq. 11, the inverse of eq. 2-5, smoothness through kappa = 0."""

import numpy as np
import pytest
from conftest import paper_eq11
from hypothesis import given
from hypothesis import strategies as st

from ckm_drake.arc import (
    UnreachableError,
    arc_inverse,
    arc_transform,
    bending_transform,
    bending_transform_derivatives,
    even_functions,
)

phis = st.floats(0, 2 * np.pi)
thetas = st.floats(1e-3, np.pi / 2)
lengths = st.floats(0.05, 0.3)


@given(phis, thetas, lengths)
def test_matches_paper_eq11(phi, theta, length):
    np.testing.assert_allclose(
        arc_transform(phi, theta / length, length), paper_eq11(phi, theta / length, length), atol=1e-12
    )


@given(phis, thetas, lengths)
def test_rotation_is_proper_and_tip_on_arc(phi, theta, length):
    X = arc_transform(phi, theta / length, length)
    R, p = X[:3, :3], X[:3, 3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    # The tip lies on a circle of radius r = 1/kappa through the origin, centred on the bending plane.
    r = length / theta
    centre = r * np.array([np.cos(phi), np.sin(phi), 0.0])
    assert np.linalg.norm(p - centre) == pytest.approx(r, rel=1e-10)
    # The tip tangent is turned by theta from z.
    assert np.arccos(np.clip(R[2, 2], -1, 1)) == pytest.approx(theta, abs=1e-9)


def test_straight_is_exactly_length_along_z():
    for length in (0.01, 0.17, 1.0):
        X = arc_transform(0.7, 0.0, length)
        np.testing.assert_array_equal(X[:3, 3], [0.0, 0.0, length])
        np.testing.assert_array_equal(X[:3, :3], np.eye(3))


@given(phis, st.floats(1e-300, 1e-2), lengths)
def test_continuous_at_zero_curvature(phi, kappa, length):
    X = arc_transform(phi, kappa, length)
    theta = kappa * length
    assert np.all(np.isfinite(X))
    # First-order expansion: p = l (theta/2 cos phi, theta/2 sin phi, 1 - theta^2/6).
    expected = length * np.array([theta / 2 * np.cos(phi), theta / 2 * np.sin(phi), 1 - theta**2 / 6])
    np.testing.assert_allclose(X[:3, 3], expected, atol=length * theta**3)


def test_series_and_closed_forms_agree_at_switch():
    t = np.array([0.05 - 1e-12, 0.05 + 1e-12])
    for f in even_functions(t):
        assert f[0] == pytest.approx(f[1], rel=1e-11, abs=1e-13)


@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), lengths)
def test_bending_derivatives_match_central_differences(tx, ty, length):
    _, dT = bending_transform_derivatives(tx, ty, length)
    x0 = np.array([tx, ty, length])
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd = (bending_transform(*(x0 + e)) - bending_transform(*(x0 - e))) / (2 * h)
        np.testing.assert_allclose(dT[k], fd, atol=1e-8)


@given(phis, thetas, lengths)
def test_inverse_round_trip(phi, theta, length):
    X = arc_transform(phi, theta / length, length)
    phi2, kappa2, length2 = arc_inverse(X[:3, 3])
    assert length2 == pytest.approx(length, rel=1e-9)
    assert kappa2 * length2 == pytest.approx(theta, rel=1e-9)
    assert np.cos(phi2 - phi) == pytest.approx(1.0, abs=1e-9)


def test_inverse_of_straight_point():
    phi, kappa, length = arc_inverse([0.0, 0.0, 0.17])
    assert kappa == 0.0 and length == pytest.approx(0.17)


@pytest.mark.parametrize(
    "point, message",
    [
        ([0.1, 0.0, -0.05], "bending angle"),  # needs more than 90 degrees
        ([0.0, 0.0, 0.0], "base"),
    ],
)
def test_inverse_rejects_unreachable(point, message):
    with pytest.raises(UnreachableError, match=message):
        arc_inverse(point, max_bending=np.pi / 2)


def test_inverse_rejects_nan():
    with pytest.raises(ValueError, match="non-finite"):
        arc_inverse([np.nan, 0.0, 0.1])
