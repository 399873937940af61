"""kinteach.spline against scipy.interpolate.CubicSpline (the reference)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline as Reference

from kinteach.spline import CubicSpline

AGREE = 1e-10  # relative to the values' scale: two float64 solves of the same system


@pytest.mark.parametrize("bc_type", ["clamped", "natural", "not-a-knot"])
@pytest.mark.parametrize("n", [2, 3, 4, 7, 200])
def test_values_and_derivatives_equal_scipys(bc_type: str, n: int) -> None:
    """On random uneven knots and 3-D values, inside and outside the knots, for nu = 0, 1, 2."""
    if bc_type == "not-a-knot" and n < 4:
        with pytest.raises(ValueError, match="n >= 4"):
            CubicSpline(np.arange(n), np.zeros((n, 3)), bc_type=bc_type)
        return
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.01, 0.2, n))
    y = rng.standard_normal((n, 3))
    x = np.concatenate([np.linspace(t[0] - 0.1, t[-1] + 0.1, 301), t])
    ours, ref = CubicSpline(t, y, axis=0, bc_type=bc_type), Reference(t, y, bc_type=bc_type)
    for nu in (0, 1, 2):
        want = ref(x, nu)
        scale = np.abs(want).max() + 1.0
        np.testing.assert_allclose(ours(x, nu), want, rtol=0, atol=AGREE * scale)
    assert ours(0.5 * (t[0] + t[1])).shape == (3,)


def test_clamped_ends_are_at_rest_and_values_interpolate() -> None:
    t = np.array([0.0, 0.3, 0.5, 1.0])
    y = np.array([0.0, 1.0, -1.0, 2.0])
    sp = CubicSpline(t, y)
    np.testing.assert_allclose(sp(t), y, atol=1e-15)
    np.testing.assert_allclose(sp(t[[0, -1]], 1), 0.0, atol=1e-12)  # round-off at u = h


def test_bad_input_says_what_is_allowed() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        CubicSpline(np.array([0.0, 1.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="bc_type must be one of"):
        CubicSpline(np.arange(3.0), np.zeros(3), bc_type="periodic")
    with pytest.raises(ValueError, match="nu must be"):
        CubicSpline(np.arange(3.0), np.zeros(3))(0.5, 3)


@pytest.mark.parametrize("bc_type", ["clamped", "natural", "not-a-knot"])
def test_the_c_solve_equals_the_python_one(bc_type: str) -> None:
    """The kernels' ``tridiag_solve`` takes ``_thomas``'s steps in the same order: the same
    slopes to the last bits (the C form runs where the kernels are built; the numpy pass of CI
    runs the Python form only, against scipy above)."""
    from kinteach import native

    if native.kernels() is None:
        pytest.skip("the C kernels are not built or are switched off (KINTEACH_NATIVE=0)")
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.001, 0.02, 3000))
    y = np.cumsum(rng.standard_normal((3000, 3)), axis=0)
    with native.numpy_only():
        ref = CubicSpline(t, y, bc_type=bc_type)
    fast = CubicSpline(t, y, bc_type=bc_type)
    x = np.linspace(t[0], t[-1], 7001)
    for nu in (0, 1, 2):
        np.testing.assert_allclose(fast(x, nu), ref(x, nu), rtol=1e-13, atol=1e-12)


def test_the_c_solve_refuses_mismatched_shapes() -> None:
    from kinteach import native

    k = native.kernels()
    if k is None:
        pytest.skip("the C kernels are not built or are switched off (KINTEACH_NATIVE=0)")
    a, b, c = np.zeros(5), np.ones(5), np.zeros(5)
    with pytest.raises(ValueError, match="d: shape"):
        k.tridiag_solve(a, b, c, np.zeros((4, 2)), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="x: shape"):
        k.tridiag_solve(a, b, c, np.zeros((5, 2)), np.zeros((5, 3)))
    x = np.zeros((5, 2))
    k.tridiag_solve(a, b, c, np.arange(10.0).reshape(5, 2), x)  # b = 1: x = d
    np.testing.assert_array_equal(x, np.arange(10.0).reshape(5, 2))
