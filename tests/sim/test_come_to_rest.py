"""kinteach.sim.setup.come_to_rest: a reference that ends moving is brought to rest smoothly."""

from __future__ import annotations

import numpy as np

from kinteach.control.reference import CartesianReference
from kinteach.sim.setup import STOP_DECEL, STOP_SPEED, come_to_rest

DT = 0.001


def _line(speed: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, 1.0 + 1e-9, DT)
    return t, np.outer(t, [speed, 0.0, 0.0])


def _peak_decel(t: np.ndarray, X: np.ndarray) -> float:
    ref = CartesianReference(t, X, dt=DT)
    return max(float(np.linalg.norm(ref.at(tk)[2])) for tk in np.arange(0.9, t[-1] + 0.05, DT))


def test_a_motion_at_rest_is_kept_as_it_is() -> None:
    t, X = _line(0.5 * STOP_SPEED)
    t2, X2 = come_to_rest(t, X, DT)
    assert t2 is t and X2 is X


def test_a_moving_end_stops_within_the_deceleration_bound() -> None:
    """0.34 m/s at the end (the dance's hand): the extension starts at that speed, ends at
    rest after T = 1.875 v / STOP_DECEL, travels v T / 2, and the reference's acceleration stays
    near STOP_DECEL. The control: the same motion without the stop, where the clamped spline
    brings 0.34 m/s to rest within one sample interval (hundreds of m/s^2)."""
    v = 0.34
    t, X = _line(v)
    t2, X2 = come_to_rest(t, X, DT)
    T = 1.875 * v / STOP_DECEL
    assert t2[-1] - t[-1] >= T - 1e-9
    assert abs((X2[-1, 0] - X[-1, 0]) - v * T / 2) < 1e-6
    speed = np.diff(X2[:, 0]) / np.diff(t2)
    assert abs(speed[len(t) - 1] - v) < 0.01 and speed[-1] < 1e-3
    assert _peak_decel(t2, X2) < 1.2 * STOP_DECEL
    assert _peak_decel(t, X) > 50 * STOP_DECEL
