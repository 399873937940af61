"""Summary statistics: tracking error and interaction windows on hand-worked samples."""

from __future__ import annotations

import math

import pytest

from kinteach.sim.stats import InteractionWindows, TrackingError

TOL = 1e-7  # the summary rounds to 0.1 um


def test_tracking_error_max_rms_final() -> None:
    """Errors 3-4-5 (5 m) and 0 give max 5, rms sqrt(25/2), final = last position."""
    e = TrackingError()
    e.add(3.0, 4.0, 0.0, 0.0, 0.0, 0.0)
    e.add(1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    d = e.as_dict()
    assert d["error_max_m"] == pytest.approx(5.0, abs=TOL)
    assert d["error_rms_m"] == pytest.approx(math.sqrt(12.5), abs=TOL)
    assert d["final"] == [1.0, 1.0, 1.0]


def test_interaction_windows_open_close_and_peak() -> None:
    """Above f_i opens a window (peak tracked), below closes it; an open one closes at finish."""
    w = InteractionWindows(f_i=5.0)
    seq = [(0.0, 0.0), (0.1, 6.0), (0.2, 9.0), (0.3, 4.9), (0.4, 5.0), (0.5, 7.0), (0.6, 8.0)]
    for t, f in seq:
        w.add(t, "ee", f)
    w.add(0.2, "elbow", 20.0)
    out = w.finish()
    assert out == [
        {"frame": "ee", "start": 0.1, "stop": 0.2, "force_max_n": 9.0},
        {"frame": "elbow", "start": 0.2, "stop": 0.2, "force_max_n": 20.0},
        {"frame": "ee", "start": 0.5, "stop": 0.6, "force_max_n": 8.0},
    ]
