"""Tests of kinteach.experiments.chatter (issue 14 item 5)."""

from __future__ import annotations

import numpy as np

from kinteach.experiments.chatter import MAX_REVERSALS, MAX_TRANSITIONS, Switching, reversals


def test_reversals_count_swings_not_noise() -> None:
    """A weight that rises once and stays has no reversal; a square wave of amplitude 1 has one
    per edge after the first; wiggles smaller than SWING do not count."""
    t = np.linspace(0.0, 1.0, 1001)
    assert reversals(np.clip(5 * t, 0, 1)) == 0
    square = (np.sin(2 * np.pi * 5 * t) > 0).astype(float)  # 10 edges
    assert reversals(square) == 9
    assert reversals(0.5 + 0.04 * np.sin(2 * np.pi * 20 * t)) == 0


def test_switching_score_is_the_worse_share_of_its_bound() -> None:
    """score > 1 exactly when either count exceeds its bound."""
    assert Switching(MAX_TRANSITIONS, MAX_REVERSALS).score == 1.0
    assert Switching(MAX_TRANSITIONS + 1, 0).score > 1.0
    assert Switching(2, 0).score < 1.0
