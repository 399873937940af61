"""Weighted Baum-Welch: monotone objective, weights as counts, ridge, re-seeding."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.hmm import learn
from kinteach.hmm.batch import initial_params, pool
from kinteach.hmm.em import FALL_TOL, RIDGE_REL, SpatialParams, baum_welch, ridge


@pytest.mark.parametrize(
    ("seed", "kw"),
    [
        (0, {}),
        (1, {"dims": 1}),
        (2, {"dims": 6, "n_demos": 3}),
        (3, {"goal_spread": 0.05, "noise": 2e-3}),
        (4, {"constant_dim": True}),
        (5, {"n_demos": 1, "samples": 120}),
    ],
)
@pytest.mark.parametrize("n_states", [3, 7])
def test_em_objective_never_decreases(demos, seed, kw, n_states):
    """Over several seeded data sets the EM objective (log-likelihood + the ridge's log-prior,
    the quantity MAP-EM maximises) is non-decreasing and no fall is reported. (The plain
    log-likelihood can dip by ~1e-5 relative near convergence as the ridge pulls; it ends
    above where it started.)"""
    _, rep = learn(demos(seed, **kw), n_states, max_iter=60, tol=1e-9)
    obj = np.array(rep.objectives)
    ll = np.array(rep.log_likelihoods)
    assert len(obj) == len(ll) >= 2
    assert np.all(np.diff(obj) >= -FALL_TOL * np.abs(obj[1:]))
    assert ll[-1] > ll[0]
    assert not rep.fell and rep.fall_iteration is None


def test_em_objective_never_decreases_with_two_gaussians(demos):
    """M = 2 (k-means start from a seeded rng): the objective is non-decreasing too."""
    _, rep = learn(demos(6), 4, 2, max_iter=40, rng=np.random.default_rng(0))
    obj = np.array(rep.objectives)
    assert np.all(np.diff(obj) >= -FALL_TOL * np.abs(obj[1:]))


def test_integer_weight_equals_repeating_the_sequence(demos):
    """Weight 2 on a sequence gives the same fit as passing it twice (weights are counts)."""
    seqs = demos(7, n_demos=3)
    a, ra = learn(seqs, 4, weights=[2.0, 1.0, 1.0], max_iter=15, tol=0.0)
    b, rb = learn([seqs[0], *seqs], 4, max_iter=15, tol=0.0)
    np.testing.assert_allclose(ra.log_likelihoods, rb.log_likelihoods, rtol=1e-10)
    np.testing.assert_allclose(a.transition, b.transition, atol=1e-10)
    np.testing.assert_allclose(a.means, b.means, atol=1e-9)
    np.testing.assert_allclose(a.covariances, b.covariances, atol=1e-9)


def test_ridge_is_relative_with_an_absolute_floor():
    """r_d = RIDGE_REL var_d, and a constant dim gets the absolute floor (not 0)."""
    X = np.column_stack([np.linspace(0, 1, 101), np.full(101, 3.0)])
    r = ridge(X, np.ones(101))
    assert r[0] == pytest.approx(RIDGE_REL * X[:, 0].var(), rel=1e-12)
    assert r[1] == 1e-12


def test_empty_component_is_reseeded_and_reported(demos):
    """A component pushed far from all data goes empty; EM re-seeds it from its start
    segment and reports its state. (With the end constraint every state owns at least one
    sample of every sequence, so it is components of mixtures that can empty.)"""
    data = pool(demos(8, n_demos=3))
    N, M = 3, 2
    r = ridge(data.X, np.ones(len(data.X)))
    start, reseed = initial_params(data, N, M, r)
    mu = start.mu.copy()
    mu[1, 1] += 50.0  # 50 m away: nothing is explained by component (1, 1)
    bad = SpatialParams(start.pi, start.A, start.c, mu, start.Sigma)
    p, log = baum_welch(
        data.X, data.lengths, data.seq_w, bad, r, max_iter=3, tol=0.0, reseed=reseed
    )
    assert log.reseeded == (1,)
    np.testing.assert_array_equal(p.mu[1, 1], start.mu[1, 1])
    assert np.all(np.isfinite(log.log_likelihoods))


def test_a_far_state_on_the_only_path_stays_finite(demos):
    """A state 50 m away that every path must cross (left-to-right, end constraint) leaves
    EM finite: its A row keeps the old values until it has evidence."""
    data = pool(demos(8, n_demos=3))
    r = ridge(data.X, np.ones(len(data.X)))
    start, _ = initial_params(data, 4, 1, r)
    mu = start.mu.copy()
    mu[1, 0] += 50.0
    bad = SpatialParams(start.pi, start.A, start.c, mu, start.Sigma)
    p, log = baum_welch(data.X, data.lengths, data.seq_w, bad, r, max_iter=5, tol=0.0)
    assert np.all(np.isfinite(log.log_likelihoods)) and np.all(np.isfinite(p.A))
    np.testing.assert_allclose(p.A.sum(axis=1), 1.0, atol=1e-12)
