"""Force profiles and the discretised low-pass filter against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from kinteach.teach.profile import (
    FilterSpec,
    ForceProfile,
    LowPassFilter,
    discrete_filter,
    step_response,
)

STEP_TOL_N = 1e-9  # N: exact discretisation, only rounding over a few thousand steps remains
MATRIX_TOL = 1e-12  # closed-form Ad, Bd against expm: rounding only


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("dt", [1e-3, 0.01, 0.3])
def test_closed_form_matrices_match_expm(order: int, dt: float) -> None:
    """The closed-form (Ad, Bd) equal expm of the augmented continuous system [[A, B], [0, 0]]."""
    w = 2 * math.pi * 1.3
    if order == 1:
        A, B = np.array([[-w]]), np.array([[w]])
    else:
        A, B = np.array([[0.0, 1.0], [-w * w, -2 * w]]), np.array([[0.0], [w * w]])
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * dt)
    Ad, Bd = discrete_filter(order, w, dt)
    np.testing.assert_allclose(np.array(Ad), E[:n, :n], atol=MATRIX_TOL)
    np.testing.assert_allclose(np.array(Bd), E[:n, n], atol=MATRIX_TOL)


@pytest.mark.parametrize("order", [1, 2])
def test_filter_matches_analytic_55N_step(order: int) -> None:
    """[Lee2011] VI: the 55 N step through the 1 Hz filter, stepped at 1 kHz from start 0.5 s to
    4 s, equals F (1 - (1 + w t) e^{-w t}) (order 2) / F (1 - e^{-w t}) (order 1) at every sample,
    and after the stop the superposed negative step, within 1e-9 N."""
    dt, F, start, stop = 1e-3, 55.0, 0.5, 4.0
    spec = FilterSpec(order, 1.0)
    prof = ForceProfile("step", F, start, stop)
    flt = LowPassFilter(spec, dt)
    worst = 0.0
    for k in range(6000):
        t = k * dt
        y = flt.output()
        flt.step(prof.magnitude(t))
        # the input switches at the first sample at or after start/stop: k = ceil(start / dt)
        t_on, t_off = math.ceil(start / dt - 1e-9) * dt, math.ceil(stop / dt - 1e-9) * dt
        exact = F * (
            step_response(order, spec.omega, t - t_on) - step_response(order, spec.omega, t - t_off)
        )
        worst = max(worst, abs(y - exact))
    assert worst <= STEP_TOL_N


def test_step_response_formula_and_pole_convention() -> None:
    """cutoff_hz sets the pole: w = 2 pi f; the order-2 -3 dB point is at sqrt(sqrt 2 - 1) w."""
    spec = FilterSpec(2, 1.0)
    assert spec.omega == pytest.approx(2 * math.pi)
    w = spec.omega
    assert step_response(2, w, 0.25) == pytest.approx(1 - (1 + w * 0.25) * math.exp(-w * 0.25))
    w3 = math.sqrt(math.sqrt(2) - 1) * w
    gain = w**2 / abs(complex(w, w3)) ** 2  # |H(j w3)| = w^2 / |j w3 + w|^2
    assert gain == pytest.approx(1 / math.sqrt(2))
    assert w3 / w == pytest.approx(0.6436, abs=1e-4)


def test_profiles_by_hand() -> None:
    """Step, trapezoid ramp and Hann pulse at hand-worked times."""
    step = ForceProfile("step", 10.0, 1.0, 3.0)
    assert [step.magnitude(t) for t in (0.99, 1.0, 2.0, 3.0)] == [0.0, 10.0, 10.0, 0.0]
    ramp = ForceProfile("ramp", 10.0, 1.0, 5.0, ramp=2.0)
    assert [ramp.magnitude(t) for t in (1.0, 2.0, 3.0, 4.0, 4.5)] == pytest.approx(
        [0.0, 5.0, 10.0, 5.0, 2.5]
    )
    open_ramp = ForceProfile("ramp", 10.0, 0.0, None, ramp=1.0)
    assert open_ramp.magnitude(100.0) == 10.0
    pulse = ForceProfile("pulse", 8.0, 2.0, 4.0)
    assert [pulse.magnitude(t) for t in (2.0, 2.5, 3.0, 3.5)] == pytest.approx([0, 4, 8, 4])


def test_profile_rejects_inconsistent_values() -> None:
    """A pulse without stop, stop before start, and a ramp longer than half the window fail."""
    with pytest.raises(ValueError, match="needs a stop time"):
        ForceProfile("pulse", 1.0, 0.0, None)
    with pytest.raises(ValueError, match="must be after start"):
        ForceProfile("step", 1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="at most half"):
        ForceProfile("ramp", 1.0, 0.0, 1.0, ramp=0.6)
