"""Divergence detection on hand-made states."""

from __future__ import annotations

import numpy as np

from kinteach.sim.monitor import LIMIT_MARGIN_RAD, VELOCITY_FACTOR, DivergenceMonitor

NAMES = ("a", "b")
Q_MIN, Q_MAX = np.array([-1.0, -2.0]), np.array([1.0, 2.0])
V_MAX = np.array([2.0, 3.0])


def _mon() -> DivergenceMonitor:
    return DivergenceMonitor(NAMES, Q_MIN, Q_MAX, V_MAX)


def test_sane_state_passes_even_slightly_past_a_soft_limit() -> None:
    """Inside limits + margin and below 3 v_max: no divergence."""
    q = np.array([1.0 + 0.5 * LIMIT_MARGIN_RAD, 0.0])
    qd = np.array([VELOCITY_FACTOR * 2.0 * 0.99, -3.0])
    assert _mon().check(0.1, q, qd) is None


def test_nan_runaway_and_blow_through_are_named() -> None:
    """Each failure kind gives a one-line cause naming the joint and the time."""
    m = _mon()
    assert "non-finite" in m.check(0.2, np.array([np.nan, 0.0]), np.zeros(2)).cause
    div = m.check(0.3, np.zeros(2), np.array([0.0, -9.5]))
    assert "runaway velocity" in div.cause and " b " in div.cause and "0.300" in div.cause
    div = m.check(0.4, np.array([0.0, -2.0 - 2 * LIMIT_MARGIN_RAD]), np.zeros(2))
    assert "blow-through" in div.cause and " b " in div.cause
    assert "\n" not in div.cause


def test_mujoco_bad_acceleration_warning_is_divergence_once() -> None:
    """A new MuJoCo bad-qacc warning (it resets the state silently) counts as divergence."""
    m = _mon()
    assert m.check(0.0, np.zeros(2), np.zeros(2), bad_qacc=0) is None
    assert "bad" in m.check(0.1, np.zeros(2), np.zeros(2), bad_qacc=1).cause
