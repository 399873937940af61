"""The warped S-motion set: durations as asked, one path, different timing."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.demo.warped import warped_s_demos


def test_durations_spread_and_the_same_path_at_different_times():
    """Five demos last 6.4-9.6 s for 8 s +-20 %; without noise they start and end at the same
    points, and half-way through their durations they are at different places (their speed is
    warped differently)."""
    demos = warped_s_demos(5, noise_std=0.0)
    assert [t[-1] for t, _ in demos] == pytest.approx([6.4, 7.2, 8.0, 8.8, 9.6], abs=0.011)
    starts = np.array([X[0] for _, X in demos])
    ends = np.array([X[-1] for _, X in demos])
    assert np.ptp(starts, axis=0).max() < 1e-12 and np.ptp(ends, axis=0).max() < 1e-3
    middles = np.array([X[len(X) // 2] for _, X in demos])
    assert np.ptp(middles[:, 0]) > 0.01
