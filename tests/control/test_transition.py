"""Tests of kinteach.control.transition ([Saveriano2015] Table I with filter, hysteresis, dwell,
release time and latch)."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.transition import TransitionRule
from kinteach.errors import InputError

DT = 0.001


def _settle(rule: TransitionRule, f: float, seconds: float = 0.5) -> int:
    """Feed a constant force long enough for the filter and dwell, return the index."""
    for _ in range(int(seconds / DT)):
        index = rule.step(f)
    return index


@pytest.mark.parametrize(
    ("force", "index"), [(0.0, 0), (4.9, 0), (5.0, 1), (10.0, 1), (14.9, 1), (15.0, 2), (40.0, 2)]
)
def test_table_1_thresholds(force: float, index: int) -> None:
    """A steady force selects T1 below f_i, T2 in [f_i, f_s), T3 from f_s on."""
    rule = TransitionRule(tau_filter=0.0)  # unfiltered, so the threshold is hit exactly
    assert _settle(rule, force) == index


def test_falling_needs_the_hysteresis_band() -> None:
    """Without the latch and the release time: from T3, a force just below f_s keeps T3; below
    f_s - hysteresis gives T2; then T1 only below f_i - hysteresis."""
    rule = TransitionRule(tau_filter=0.0, hysteresis=1.0, release=0.0, latch=False)
    assert _settle(rule, 20.0) == 2
    assert _settle(rule, 14.2) == 2
    assert _settle(rule, 13.9) == 1
    assert _settle(rule, 4.5) == 1
    assert _settle(rule, 3.9) == 0


def test_latch_keeps_the_teacher_first_until_release() -> None:
    """With the latch (default), a force that falls from T3 into T2's band keeps T3; it falls
    to T1 only below f_i - hysteresis, and only after the release time."""
    rule = TransitionRule(tau_filter=0.0)
    assert _settle(rule, 20.0) == 2
    assert _settle(rule, 8.0, seconds=3.0) == 2
    assert _settle(rule, 1.0, seconds=0.9) == 2  # below f_i - h for less than release = 1 s
    assert _settle(rule, 1.0, seconds=0.2) == 0


def test_release_time_ignores_short_dips() -> None:
    """A force hovering at 17 N with 0.5 s dips to 3 N every 1.5 s never leaves T3 (release
    1 s); rising stays immediate (a push is followed within the filter's time)."""
    rule = TransitionRule(latch=False, hysteresis=1.0)
    t = np.arange(0.0, 10.0, DT)
    f = np.where((t % 1.5) < 1.0, 17.0, 3.0)
    idx = np.array([rule.step(v) for v in f])
    assert np.count_nonzero(np.diff(idx)) <= 2  # 0 -> (1 ->) 2 once
    assert idx[int(0.2 / DT)] == 2


def _spring_teacher(rule: TransitionRule, v_ref: float, seconds: float = 9.0) -> int:
    """Transitions of a 1-D toy of the closed loop that chattered (issue 14): the reference
    moves at ``v_ref`` (m/s); a hand (a 3000 N/m spring, at most 40 N) holds the point 20 mm
    ahead of it; in T3 the robot yields at ``c f`` (c = 0.005 m/(N s)), otherwise it tracks the
    reference (returning at up to 0.1 m/s)."""
    e, n, last = 0.0, 0, 0  # e: robot - reference, m
    for _ in range(int(seconds / DT)):
        f = min(3000.0 * max(0.02 - e, 0.0), 40.0)  # N
        k = rule.step(f)
        v = 0.005 * f - v_ref if k == 2 else -min(0.1, 10.0 * e)  # de/dt
        e += v * DT
        n += k != last
        last = k
    return n


def test_spring_teacher_holding_a_moving_point_causes_few_transitions() -> None:
    """A hand holding a point ahead of a moving reference (a-goal's teacher): with latch and
    release the rule rises once (T1 -> T2 -> T3) and stays; without them (the earlier rule:
    1 N hysteresis, 20 ms filter) it limit-cycles between T2 and T3."""
    assert _spring_teacher(TransitionRule(), v_ref=0.05) <= 2
    old = TransitionRule(hysteresis=1.0, tau_filter=0.02, release=0.0, latch=False)
    assert _spring_teacher(old, v_ref=0.05) > 20


def test_a_still_hand_at_zero_force_is_a_release() -> None:
    """A hand holding a still point: the robot arrives, the force decays to zero, and after the
    release time the rule falls (the hand let go, as far as the force says); it then rises again
    as the robot pulls back against the hand: at most 3 transitions per release time, where the
    earlier rule made more than 3 per second."""
    n = _spring_teacher(TransitionRule(), v_ref=0.0, seconds=9.0)
    assert n <= 3 * 9 / 1.0
    old = TransitionRule(hysteresis=1.0, tau_filter=0.02, release=0.0, latch=False)
    assert _spring_teacher(old, v_ref=0.0, seconds=9.0) > 3 * 9


def test_dwell_limits_the_switching_rate() -> None:
    """A force toggling every step between 0 and 30 N: changes are at least `dwell` apart."""
    rule = TransitionRule(tau_filter=0.0, dwell=0.05, release=0.0)
    idx = np.array([rule.step(30.0 if k % 2 else 0.0) for k in range(2000)])
    changes = np.flatnonzero(np.diff(idx))
    assert changes.size > 2
    assert np.diff(changes).min() >= round(0.05 / DT)


def test_filter_time_constant() -> None:
    """A 10 N step reaches 1 - 1/e of its value after tau_filter (first-order low-pass)."""
    rule = TransitionRule(tau_filter=0.02)
    for _ in range(20):
        rule.step(10.0)
    assert rule.filtered_force == pytest.approx(10.0 * (1 - np.exp(-1.0)), rel=1e-9)


def test_equal_thresholds_put_interaction_first_directly() -> None:
    """f_i = f_s: index 1 is never used; above the threshold T3 ([T_ic, T_ee]) directly."""
    rule = TransitionRule(f_i=8.0, f_s=8.0, tau_filter=0.0)
    seen = {
        rule.step(f) for f in np.concatenate([np.linspace(0, 20, 500), np.linspace(20, 0, 500)])
    }
    assert seen == {0, 2}
    assert _settle(rule, 8.0) == 2


def test_bad_parameters_are_input_errors() -> None:
    """f_s < f_i, hysteresis >= f_i, negative or NaN values are InputErrors naming the field."""
    for kwargs, field in (
        ({"f_i": 10.0, "f_s": 5.0}, "f_s"),
        ({"hysteresis": 5.0}, "hysteresis"),
        ({"tau_filter": -1.0}, "tau_filter"),
        ({"f_i": float("nan")}, "f_i"),
        ({"dt": 0.0}, "dt"),
        ({"release": -0.1}, "release"),
    ):
        with pytest.raises(InputError, match=field):
            TransitionRule(**kwargs)
