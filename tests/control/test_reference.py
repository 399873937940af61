"""Spline references: exact on cubics, derivatives consistent, held outside the samples."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.reference import CartesianReference, JointReference
from kinteach.errors import InputError

EXACT_TOL = 1e-9  # a cubic spline reproduces a cubic polynomial up to round-off
FD_TOL = 1e-5  # rad/s: central differences err by h^2/6 |jerk| (h = 1 ms, |jerk| <~ 60 here)


def _cubic(t):
    return np.stack([1 + 2 * t - t**2 + 0.5 * t**3, -(t**3), 3 * t], axis=1)


def test_not_a_knot_spline_reproduces_a_cubic_on_and_off_the_grid() -> None:
    """With not-a-knot ends the reference of a cubic polynomial is that polynomial: position,
    velocity and acceleration, at grid times and between them."""
    t = np.linspace(0.0, 2.0, 21)
    ref = CartesianReference(t, _cubic(t), dt=1e-3, bc_type="not-a-knot")
    for tq in (0.25, 1.0, 1.2345, 1.999):
        p, v, a = ref.at(tq)
        np.testing.assert_allclose(p, _cubic(np.array([tq]))[0], atol=EXACT_TOL)
        np.testing.assert_allclose(v, [2 - 2 * tq + 1.5 * tq**2, -3 * tq**2, 3], atol=EXACT_TOL)
        np.testing.assert_allclose(a, [-2 + 3 * tq, -6 * tq, 0], atol=EXACT_TOL)


def test_holds_before_the_start_and_after_the_end_with_zero_rates() -> None:
    """Before t[0] and after t[-1] the reference is the first / last sample, v = a = 0."""
    t = np.linspace(1.0, 3.0, 11)
    X = _cubic(t)
    ref = CartesianReference(t, X)
    for tq, row in ((0.0, 0), (0.9999, 0), (3.0, -1), (7.0, -1)):
        p, v, a = ref.at(tq)
        np.testing.assert_allclose(p, X[row], atol=EXACT_TOL)
        assert not v.any() and not a.any()


def test_clamped_table_velocity_matches_finite_differences() -> None:
    """The tabulated velocity is the derivative of the tabulated position, and the clamped
    ends start and stop at rest (continuous with the holds)."""
    t = np.linspace(0.0, 1.0, 11)
    s = t
    b = 10 * s**3 - 15 * s**4 + 6 * s**5  # min-jerk: at rest at both ends
    Q = np.stack([b, -0.5 * b], axis=1)
    ref = JointReference(t, Q, dt=1e-3)
    P, V, _A = ref.table
    fd = (P[2:] - P[:-2]) / 2e-3
    np.testing.assert_allclose(V[1:-1], fd, atol=FD_TOL)
    assert np.abs(V[0]).max() < EXACT_TOL and np.abs(V[-1]).max() < EXACT_TOL


def test_returned_arrays_are_read_only() -> None:
    """at() returns views of the table that callers cannot corrupt."""
    t = np.linspace(0.0, 1.0, 5)
    ref = CartesianReference(t, _cubic(t))
    p, _, _ = ref.at(0.5)
    with pytest.raises(ValueError, match="read-only"):
        p[0] = 1.0


@pytest.mark.parametrize(
    ("t", "X"),
    [
        (np.array([0.0, 1.0, 1.0]), np.zeros((3, 3))),
        (np.array([0.0]), np.zeros((1, 3))),
        (np.array([0.0, 1.0]), np.array([[0.0, 0, 0], [np.nan, 0, 0]])),
        (np.array([0.0, 1.0]), np.zeros((2, 2))),
    ],
)
def test_bad_samples_are_input_errors(t, X) -> None:
    """Non-increasing times, one sample, NaN and a wrong width are InputErrors."""
    with pytest.raises(InputError):
        CartesianReference(t, X)
