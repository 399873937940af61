"""Run warnings (kinteach.sim.alerts): tracking beyond the bound and phantom contact, each
issued once per onset, silent while and just after a teacher pushes."""

from __future__ import annotations

from kinteach.sim.alerts import MAX_PER_KIND, RELEASE_S, TRACKING_BOUND_M, RunAlerts


def _feed(a: RunAlerts, samples) -> None:
    for t, err, f_est, f_app in samples:
        a.sample(t, "ee", err, f_est, f_app)


def test_tracking_warning_once_per_onset() -> None:
    """An error above the bound for 1 s gives one warning at its start; a second episode a
    second one; an error below the bound none."""
    a = RunAlerts(f_i=5.0)
    big, small = 2 * TRACKING_BOUND_M, 0.5 * TRACKING_BOUND_M
    _feed(a, [(k * 0.01, small, 0.0, 0.0) for k in range(100)])
    assert a.as_list() == []
    _feed(a, [(1 + k * 0.01, big, 0.0, 0.0) for k in range(100)])
    _feed(a, [(2 + k * 0.01, small, 0.0, 0.0) for k in range(10)])
    _feed(a, [(3 + k * 0.01, big, 0.0, 0.0) for k in range(10)])
    w = a.as_list()
    assert [x["kind"] for x in w] == ["tracking", "tracking"] and [x["t"] for x in w] == [1.0, 3.0]
    assert set(w[0]) == {"kind", "t", "message"} and "ee" in w[0]["message"]


def test_no_warning_while_or_just_after_a_teacher_pushes() -> None:
    """A large error and a large estimate during a push, and for RELEASE_S after it, are what
    teaching does: no warning; the same after RELEASE_S is one of each kind."""
    a = RunAlerts(f_i=5.0)
    _feed(a, [(k * 0.01, 0.05, 20.0, 20.0) for k in range(100)])  # pushing
    _feed(a, [(1 + k * 0.01, 0.05, 8.0, 0.0) for k in range(int(RELEASE_S * 100))])
    assert a.as_list() == []
    _feed(a, [(1 + RELEASE_S + 0.01 + k * 0.01, 0.05, 8.0, 0.0) for k in range(5)])
    assert sorted(x["kind"] for x in a.as_list()) == ["phantom_contact", "tracking"]


def test_warnings_are_capped() -> None:
    """At most MAX_PER_KIND warnings of a kind, however often the condition starts."""
    a = RunAlerts(f_i=5.0)
    for k in range(3 * MAX_PER_KIND):
        _feed(a, [(2 * k, 0.0, 9.0, 0.0), (2 * k + 1, 0.0, 0.0, 0.0)])
    assert len(a.as_list()) == MAX_PER_KIND
