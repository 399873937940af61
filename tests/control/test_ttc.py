"""Tests of kinteach.control.ttc (barycentric weights of [Saveriano2015] eqs. 1-5, Theorem 1)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kinteach.control.tasks import DEFINITIONS, DEFINITIONS_NULLSPACE
from kinteach.control.ttc import SETTLE_FRACTION, TaskTransitionController, transition_gains
from kinteach.errors import InputError

SIMPLEX = 1e-12  # sum-to-one and nonnegativity, through thousands of steps of rounding
NORM_SLACK = 1e-12  # relative slack on Theorem 1's bound (rounding in the blend)
ULP = 2.3e-16  # one unit in the last place at 1.0 (twice 2^-53)
ODE = 1e-7  # agreement of the exact discretization with an adaptive ODE solve (rtol 1e-10)


def _random_switching(rng: np.random.Generator, l: int, steps: int) -> np.ndarray:
    """Target indices that hold for random durations of 1 step .. 0.5 s."""
    targets = np.empty(steps, dtype=int)
    k = 0
    while k < steps:
        n = int(rng.integers(1, 500))
        targets[k : k + n] = rng.integers(0, l)
        k += n
    return targets


@pytest.mark.parametrize("order_s", [0, 1, 2, 3])
def test_weights_stay_in_simplex_through_random_switching(order_s: int) -> None:
    """w >= 0 and sum(w) = 1 (<= 1e-12) at every step, for any switching sequence."""
    rng = np.random.default_rng(order_s)
    ttc = TaskTransitionController(DEFINITIONS_NULLSPACE, order_s=order_s)
    worst_sum, worst_neg = 0.0, 0.0
    for target in _random_switching(rng, 3, 6000):
        w = ttc.step(int(target))
        raw = ttc._X[0]  # the unclipped linear state: the property holds before clipping too
        worst_sum = max(worst_sum, abs(w.sum() - 1.0), abs(raw.sum() - 1.0))
        worst_neg = min(worst_neg, float(w.min()), float(raw.min()) + SIMPLEX)
    assert worst_sum <= SIMPLEX
    assert worst_neg >= 0.0


def test_theorem_1_norm_bound_on_random_velocities() -> None:
    """||sum_j w_j qdot^j|| <= max_j ||qdot^j|| at every step, random qdot^j each step."""
    rng = np.random.default_rng(10)
    ttc = TaskTransitionController(DEFINITIONS)
    for target in _random_switching(rng, 3, 4000):
        ttc.step(int(target))
        qdots = rng.normal(size=(3, 7)) * rng.uniform(0.1, 3.0, size=(3, 1))
        bound = np.linalg.norm(qdots, axis=1).max()
        assert np.linalg.norm(ttc.blend(qdots)) <= bound * (1 + NORM_SLACK)


def _worst_step_change(qdots: np.ndarray, dt: float, seed: int) -> tuple[float, float]:
    """Largest per-step change of the blended qdot over random switching, and its bound."""
    rng = np.random.default_rng(seed)
    ttc = TaskTransitionController(DEFINITIONS, dt=dt)
    bound = ttc.max_weight_rate() * dt * np.linalg.norm(qdots, axis=1).max()
    prev = ttc.blend(qdots)
    worst = 0.0
    steps = int(round(5.0 / dt))
    k = 0
    while k < steps:  # the same switching times in seconds for every dt
        n = int(round(rng.uniform(0.001, 0.5) / dt))
        target = int(rng.integers(0, 3))
        for _ in range(n):
            ttc.step(target)
            cur = ttc.blend(qdots)
            worst = max(worst, float(np.linalg.norm(cur - prev)))
            prev = cur
        k += n
    return worst, bound


def test_no_jump_when_switching_against_a_hard_switch() -> None:
    """Per-step change of the blended qdot <= max_weight_rate * dt * max||qdot^j|| (it scales
    with dt), while a hard switch jumps by ||qdot^1 - qdot^3|| in one step whatever dt."""
    qdots = np.random.default_rng(11).normal(size=(3, 7))
    hard_jump = float(np.linalg.norm(qdots[0] - qdots[2]))
    worst, bound = _worst_step_change(qdots, 0.001, seed=12)
    worst_half, bound_half = _worst_step_change(qdots, 0.0005, seed=12)
    assert worst <= bound and worst_half <= bound_half
    assert worst < 0.05 * hard_jump  # 1 kHz: a few % of the hard jump per step
    assert worst_half < 0.6 * worst  # halving dt halves the per-step change: O(dt)


def test_unused_definition_keeps_zero_weight_then_rises_smoothly() -> None:
    """Weights not targeted stay exactly 0; after a switch the new weight rises monotonically
    and reaches 98 % at the settling time (s = 1)."""
    ttc = TaskTransitionController(DEFINITIONS, settling_time=0.3, dt=0.001)
    for _ in range(100):
        w = ttc.step(0)
        assert w[1] == 0.0 and w[2] == 0.0 and w[0] == 1.0
    assert ttc.active() == [0]
    history = np.array([ttc.step(2) for _ in range(600)])  # (600, 3)
    assert np.all(np.diff(history[:, 2]) >= 0.0)
    assert history[:, 1].max() == 0.0
    assert history[298, 2] < 1.0 - SETTLE_FRACTION <= history[300, 2]
    assert np.abs(np.diff(history[:3, 2])).max() < 1e-3  # starts with zero slope (C^1)
    for _ in range(3000):
        ttc.step(0)
    assert ttc.active() == [0, 2] and ttc.active(1e-6) == [0]  # index 2 decays, never exactly 0


@pytest.mark.parametrize("order_s", [0, 1, 2])
def test_discrete_weights_match_the_ode(order_s: int) -> None:
    """The expm discretization equals an accurate solve of eq. 2 (piecewise-constant w_d)."""
    dt, steps = 0.001, 400
    ttc = TaskTransitionController(DEFINITIONS, order_s=order_s, dt=dt)
    k = transition_gains(order_s, 0.3)
    n = order_s + 1

    def rhs(_t: float, x: np.ndarray, wd: float) -> np.ndarray:
        dx = np.empty(n)
        dx[:-1] = x[1:]
        dx[-1] = -k[1:] @ x[1:] + k[0] * (wd - x[0]) if n > 1 else k[0] * (wd - x[0])
        return dx

    x = np.zeros(n)  # component 1 starts at 0 and is targeted for 150 steps
    for i in range(steps):
        wd = 1.0 if i < 150 else 0.0
        x = solve_ivp(rhs, (0, dt), x, args=(wd,), rtol=1e-10, atol=1e-13).y[:, -1]
        w = ttc.step(1 if i < 150 else 0)
        assert w[1] == pytest.approx(x[0], abs=ODE)


def test_gains_give_the_requested_settling_time() -> None:
    """transition_gains: k_0 = omega^2, k_1 = 2 omega for s = 1, with (1 + wT) e^-wT = 0.02."""
    k0, k1 = transition_gains(1, 0.3)
    omega = k1 / 2.0
    assert k0 == pytest.approx(omega**2, rel=1e-12)
    assert (1 + omega * 0.3) * np.exp(-omega * 0.3) == pytest.approx(SETTLE_FRACTION, rel=1e-9)


def test_blend_is_eq_1() -> None:
    """blend returns sum_j w_j qdot^j with the current weights."""
    ttc = TaskTransitionController(DEFINITIONS)
    for _ in range(50):
        ttc.step(1)
    qdots = np.arange(21.0).reshape(3, 7)
    np.testing.assert_allclose(ttc.blend(qdots), ttc.weights @ qdots, rtol=1e-15)
    assert ttc.definitions == DEFINITIONS


def test_bad_configuration_is_an_input_error() -> None:
    """Non-positive settling time or dt, a bad order and no definitions are InputErrors."""
    for kwargs in ({"settling_time": 0.0}, {"dt": -1.0}, {"order_s": -1}, {"initial_index": 3}):
        with pytest.raises(InputError):
            TaskTransitionController(DEFINITIONS, **kwargs)
    with pytest.raises(InputError):
        TaskTransitionController([])


@pytest.mark.parametrize("order_s", [0, 1, 2, 3])
def test_discrete_step_response_is_monotone(order_s: int) -> None:
    """The precondition of the nonnegativity proof: the sampled unit step response rises
    monotonically from 0 to 1 (no overshoot) for every order."""
    ttc = TaskTransitionController(DEFINITIONS, order_s=order_s)
    h = np.array([ttc.step(1)[1] for _ in range(3000)])
    assert np.all(np.diff(h) >= -ULP)  # renormalization near 1 can cost one ulp
    assert h[0] >= 0.0 and h[-1] == pytest.approx(1.0, abs=1e-6) and h.max() <= 1.0


@pytest.mark.parametrize("order_s", [0, 1, 3])
def test_step_equals_the_plain_discrete_update(order_s: int) -> None:
    """step()'s in-place column add and Python-float clipping give the plain update
    X <- A_d X, X[:, target] += B_d, w = max(X[0], 0) / sum, and active() reads the same
    state, through random switching."""
    rng = np.random.default_rng(40 + order_s)
    ttc = TaskTransitionController(DEFINITIONS_NULLSPACE, order_s=order_s)
    X = np.zeros((order_s + 1, 3))
    X[0, 0] = 1.0
    for target in _random_switching(rng, 3, 2000):
        w = ttc.step(int(target))
        X = ttc.A_d @ X
        X[:, target] += ttc.B_d
        w_ref = np.maximum(X[0], 0.0)
        w_ref /= w_ref.sum()
        np.testing.assert_allclose(w, w_ref, rtol=0, atol=1e-15)
        assert ttc.active(1e-6) == [j for j in range(3) if X[0, j] > 1e-6]
