"""Batch learning: structure of A, PD covariances, time order, input errors, speed target."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.hmm import HMM, generate, learn
from kinteach.hmm._errors import HMMInputError
from kinteach.hmm.model import STOCHASTIC_TOL


def assert_structure(model: HMM) -> None:
    A = model.transition
    np.testing.assert_allclose(A.sum(axis=1), 1.0, atol=STOCHASTIC_TOL)
    assert np.all(A[~(np.eye(len(A), dtype=bool) | np.eye(len(A), k=1, dtype=bool))] == 0)
    S = model.covariances
    np.testing.assert_array_equal(S, np.swapaxes(S, -1, -2))
    assert np.all(np.linalg.eigvalsh(S) > 0)
    # the Schur complement ssS - stS ttS^-1 tsS is PD too (conditional variance > 0)
    schur = S[..., 1:, 1:] - S[..., 1:, :1] @ S[..., :1, 1:] / S[..., :1, :1]
    assert np.all(np.linalg.eigvalsh(schur) > 0)


@pytest.mark.parametrize(
    ("n_states", "kw"),
    [(7, {}), (20, {}), (20, {"constant_dim": True}), (5, {"constant_dim": True, "dims": 2})],
)
def test_rows_sum_to_one_left_to_right_and_covariances_pd(demos, n_states, kw):
    """A is stochastic and left-to-right; every Sigma is symmetric PD (20 states, const dim)."""
    model, rep = learn(demos(10, **kw), n_states)
    assert_structure(model)
    assert model.n_states == n_states and model.dt == pytest.approx(0.01)
    np.testing.assert_array_equal(model.initial, np.eye(n_states)[0])


def test_states_are_in_time_order(demos):
    """tmu increases with the state index (time-ordered start, left-to-right A)."""
    model, _ = learn(demos(11), 7)
    assert np.all(np.diff(model.means[:, 0, 0]) > 0)
    assert model.means[0, 0, 0] >= 0.0  # times from each demo's start


#: Margin on the demos' envelope: 4 x the demos' sensor noise std (0.5 mm).
ENVELOPE_MARGIN = 4 * 5e-4  # m


def test_generated_mean_stays_within_the_demos_spread(demos):
    """At every time of the generated trajectory the mean lies within the envelope of the
    demos at the same time since their start (raw time, as the model; a demo that has ended
    holds its last sample), up to the sensor-noise margin (so the goal lies among the demos'
    goals)."""
    seqs = demos(12, n_demos=5)
    model, _ = learn(seqs, 7)
    traj = generate(model)
    at_t = np.stack(
        [np.column_stack([np.interp(traj.t, t - t[0], x) for x in X.T]) for t, X in seqs]
    )  # (E, T, D)
    lo, hi = at_t.min(axis=0), at_t.max(axis=0)
    assert np.all(traj.mean >= lo - ENVELOPE_MARGIN)
    assert np.all(traj.mean <= hi + ENVELOPE_MARGIN)


def test_two_gaussians_per_state(demos):
    """M = 2 fits, stays valid, and its mixture weights are stochastic."""
    model, _ = learn(demos(13), 4, 2, rng=np.random.default_rng(3))
    assert model.n_gaussians == 2
    assert_structure(model)
    np.testing.assert_allclose(model.weights.sum(axis=1), 1.0, atol=STOCHASTIC_TOL)
    for method in ("continuous", "duration"):
        traj = generate(model, method=method)
        assert np.all(np.isfinite(traj.mean)) and np.all(traj.var > 0)


def test_one_state_and_one_dim(demos):
    """N = 1 and D = 1 are valid edge cases: A = [[1]], the generated mean is finite."""
    model, _ = learn(demos(14, dims=1), 1)
    np.testing.assert_array_equal(model.transition, [[1.0]])
    assert np.all(np.isfinite(generate(model).mean))


@pytest.mark.parametrize(
    ("args", "kw", "match"),
    [
        (([],), {"n_states": 3}, "no sequences"),
        (([(np.arange(5.0), np.zeros((4, 2)))],), {"n_states": 2}, "T >= 2"),
        (([(np.array([0.0, 1, 1, 2]), np.zeros((4, 1)))],), {"n_states": 2}, "increasing"),
        (([(np.arange(4.0), np.full((4, 1), np.nan))],), {"n_states": 2}, "NaN"),
        (([(np.arange(4.0), np.zeros((4, 1)))],), {"n_states": 5}, "at least"),
        (([(np.arange(4.0), np.zeros((4, 1)))],), {"n_states": 2, "weights": [-1]}, "weights"),
    ],
)
def test_bad_input_raises_input_error(args, kw, match):
    """Bad sequences raise HMMInputError (an InputError for the CLI and a ValueError)."""
    with pytest.raises(HMMInputError, match=match):
        learn(*args, **kw)
