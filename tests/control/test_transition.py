"""Tests of kinteach.control.transition ([Saveriano2015] Table I with filter, hysteresis, dwell)."""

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
    """From T3, a force just below f_s keeps T3; below f_s - hysteresis gives T2; then T1
    only below f_i - hysteresis."""
    rule = TransitionRule(tau_filter=0.0)
    assert _settle(rule, 20.0) == 2
    assert _settle(rule, 14.2) == 2
    assert _settle(rule, 13.9) == 1
    assert _settle(rule, 4.5) == 1
    assert _settle(rule, 3.9) == 0


def test_no_chatter_on_noisy_force_around_threshold() -> None:
    """A force of f_i + 0.2 N with 2 N white noise: the index changes at most once (rising),
    where a raw threshold on the noisy samples changes hundreds of times."""
    rng = np.random.default_rng(0)
    f = 5.2 + 2.0 * rng.normal(size=3000)
    rule = TransitionRule()
    idx = np.array([rule.step(abs(v)) for v in f])
    raw = (np.abs(f) >= 5.0).astype(int)
    assert np.count_nonzero(np.diff(idx)) <= 1
    assert np.count_nonzero(np.diff(raw)) > 500


def test_dwell_limits_the_switching_rate() -> None:
    """A force toggling every step between 0 and 30 N: changes are at least `dwell` apart."""
    rule = TransitionRule(tau_filter=0.0, dwell=0.05)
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
    ):
        with pytest.raises(InputError, match=field):
            TransitionRule(**kwargs)
