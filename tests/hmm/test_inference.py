"""Forward-backward, log-likelihood and Viterbi against hmmlearn and brute-force enumeration."""

from __future__ import annotations

import itertools

import hmmlearn.hmm as hmmlearn
import numpy as np
import pytest

from kinteach.hmm import forward_backward, learn, loglikelihood, posterior, viterbi
from kinteach.hmm import inference as inf
from kinteach.hmm import recursions as rec
from kinteach.hmm.emission import gaussian_logpdf

REL_LL = 1e-8  # relative agreement of two float64 implementations of the same sum
ABS_GAMMA = 1e-8  # posteriors are probabilities in [0, 1]
SAME = 1e-12  # two scaled float64 recursions doing the same products in another order


def random_problem(seed: int, N: int = 4, D: int = 2, lengths=(40, 25, 33)):
    rng = np.random.default_rng(seed)
    L = int(sum(lengths))
    mu = rng.standard_normal((N, D))
    Q = rng.standard_normal((N, D, D)) * 0.5
    Sigma = Q @ np.swapaxes(Q, 1, 2) + 0.3 * np.eye(D)
    path = np.sort(rng.integers(0, N, L))
    X = mu[path] + 0.7 * rng.standard_normal((L, D))
    stay = rng.uniform(0.6, 0.95, N)
    A = np.diag(stay) + np.diag(1 - stay[:-1], 1)
    A[-1, -1] = 1.0
    pi = np.zeros(N)
    pi[0] = 1.0
    return X, np.array(lengths), pi, A, mu, Sigma


def brute_force(logB, pi, A):
    """log P(O), gamma and xi of one sequence by enumerating every state path."""
    T, N = logB.shape
    with np.errstate(divide="ignore"):
        lA, lpi = np.log(A), np.log(pi)
    paths = np.array(list(itertools.product(range(N), repeat=T)))
    lp = lpi[paths[:, 0]] + logB[np.arange(T), paths].sum(axis=1)
    lp += lA[paths[:, :-1], paths[:, 1:]].sum(axis=1)
    ll = np.logaddexp.reduce(lp)
    w = np.exp(lp - ll)
    gamma = np.zeros((T, N))
    xi = np.zeros((N, N))
    for t in range(T):
        np.add.at(gamma[t], paths[:, t], w)
        if t:
            np.add.at(xi, (paths[:, t - 1], paths[:, t]), w)
    return ll, gamma, xi, paths[np.argmax(lp)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_loglik_gamma_and_path_equal_hmmlearn(seed):
    """Same parameters: score to 1e-8 relative, posteriors and Viterbi path equal hmmlearn's."""
    X, lengths, pi, A, mu, Sigma = random_problem(seed)
    logB = gaussian_logpdf(X, mu, Sigma)
    post = forward_backward(logB, lengths, pi, A)
    h = hmmlearn.GaussianHMM(len(pi), covariance_type="full", init_params="", params="")
    h.startprob_, h.transmat_, h.means_, h.covars_ = pi, A, mu, Sigma
    assert post.loglik.sum() == pytest.approx(h.score(X, lengths), rel=REL_LL)
    np.testing.assert_allclose(post.gamma, h.predict_proba(X, lengths), atol=ABS_GAMMA)
    path, _ = inf.viterbi_paths(logB, lengths, pi, A)
    _, hpath = h.decode(X, lengths)
    np.testing.assert_array_equal(path, hpath)


def test_model_level_functions_equal_hmmlearn_on_a_learned_primitive(demos):
    """loglikelihood/viterbi of a learned primitive (spatial part) equal hmmlearn's."""
    seqs = demos(3)
    model, _ = learn(seqs, 5)
    smu, ssS = model.spatial()
    h = hmmlearn.GaussianHMM(5, covariance_type="full", init_params="", params="")
    h.startprob_, h.transmat_ = model.initial, model.transition
    h.means_, h.covars_ = smu[:, 0], ssS[:, 0]
    X = seqs[1][1]
    assert loglikelihood(model, X) == pytest.approx(h.score(X), rel=REL_LL)
    np.testing.assert_array_equal(viterbi(model, X), h.decode(X)[1])
    np.testing.assert_allclose(posterior(model, X).gamma, h.predict_proba(X), atol=ABS_GAMMA)


@pytest.mark.parametrize("end_state", [False, True])
def test_forward_backward_equals_path_enumeration(end_state):
    """log P(O), gamma and summed xi equal the sums over all N^T state paths (N=3, T=7)."""
    X, _, pi, A, mu, Sigma = random_problem(5, N=3, D=2, lengths=(7,))
    logB = gaussian_logpdf(X, mu, Sigma)
    post = forward_backward(logB, np.array([7]), pi, A, end_state=end_state)
    lB = inf.end_in_last_state(logB, np.array([7])) if end_state else logB
    ll, gamma, xi, best = brute_force(lB, pi, A)
    assert post.loglik[0] == pytest.approx(ll, rel=REL_LL)
    np.testing.assert_allclose(post.gamma, gamma, atol=ABS_GAMMA)
    np.testing.assert_allclose(post.xi[0], xi, atol=ABS_GAMMA)
    np.testing.assert_allclose(post.gamma_prev[0], gamma[:-1].sum(axis=0), atol=ABS_GAMMA)
    path, _ = inf.viterbi_paths(logB, np.array([7]), pi, A, end_state=end_state)
    np.testing.assert_array_equal(path, best)


def test_blocked_and_log_space_paths_agree(monkeypatch):
    """The blocked scaled recursion and the log-space fallback give the same posteriors."""
    X, lengths, pi, A, mu, Sigma = random_problem(7, N=5, D=3, lengths=(300, 17, 1, 129))
    logB = gaussian_logpdf(X, mu, Sigma)
    fast = forward_backward(logB, lengths, pi, A)
    assert not fast.log_space
    monkeypatch.setattr(inf, "_by_state_sweeps", lambda *a: None)  # force the fallback
    monkeypatch.setattr(rec, "blocked_alpha_beta", lambda *a: None)
    monkeypatch.setattr(rec, "batched_alpha_beta", lambda *a: None)
    slow = forward_backward(logB, lengths, pi, A)
    assert slow.log_space
    np.testing.assert_allclose(fast.loglik, slow.loglik, rtol=REL_LL)
    np.testing.assert_allclose(fast.gamma, slow.gamma, atol=ABS_GAMMA)
    np.testing.assert_allclose(fast.xi, slow.xi, atol=1e-6)


def test_sharp_emissions_fall_back_and_stay_finite():
    """Emissions sharp enough to underflow a block product still give finite, exact results."""
    X, lengths, pi, A, mu, Sigma = random_problem(8, N=4, D=2, lengths=(200,))
    logB = gaussian_logpdf(X, mu, Sigma * 1e-6)  # differences of ~1e6 nats between states
    post = forward_backward(logB, lengths, pi, A)
    assert np.all(np.isfinite(post.gamma)) and np.isfinite(post.loglik[0])
    h = hmmlearn.GaussianHMM(4, covariance_type="full", init_params="", params="")
    h.startprob_, h.transmat_, h.means_, h.covars_ = pi, A, mu, Sigma * 1e-6
    assert post.loglik[0] == pytest.approx(h.score(X), rel=REL_LL)


@pytest.mark.parametrize("end_state", [False, True])
def test_state_sweeps_equal_the_blocked_recursion(monkeypatch, end_state):
    """The per-state bidiagonal solves give the same log-likelihoods, gamma, xi and gamma_prev
    as the blocked scaled recursion, on unequal sequences (including one of a single sample,
    which the end constraint rules out)."""
    short = 7 if end_state else 1
    X, lengths, pi, A, mu, Sigma = random_problem(9, N=6, D=3, lengths=(300, short, 57, 129))
    logB = gaussian_logpdf(X, mu, Sigma)
    fast = forward_backward(logB, lengths, pi, A, end_state=end_state)
    monkeypatch.setattr(inf, "_by_state_sweeps", lambda *a: None)
    ref = forward_backward(logB, lengths, pi, A, end_state=end_state)
    assert not fast.log_space and not ref.log_space
    np.testing.assert_allclose(fast.loglik, ref.loglik, rtol=SAME)
    np.testing.assert_allclose(fast.gamma, ref.gamma, atol=SAME)
    np.testing.assert_allclose(fast.xi, ref.xi, rtol=SAME, atol=SAME)
    np.testing.assert_allclose(fast.gamma_prev, ref.gamma_prev, rtol=SAME, atol=SAME)


def test_state_sweeps_refuse_an_underflowing_sequence(monkeypatch):
    """A sequence whose scaled likelihood falls below SWEEP_FLOOR is handed to the
    renormalising recursions, and the result still equals hmmlearn's."""
    X, lengths, pi, A, mu, Sigma = random_problem(3, N=4, D=2, lengths=(2000,))
    logB = gaussian_logpdf(X, mu, Sigma * 0.05)  # sharp: ~-5000 nats below the best state
    used = []
    orig = inf._by_state_sweeps
    monkeypatch.setattr(inf, "_by_state_sweeps", lambda *a: used.append(orig(*a)) or used[-1])
    post = forward_backward(logB, lengths, pi, A)
    assert used == [None]
    h = hmmlearn.GaussianHMM(4, covariance_type="full", init_params="", params="")
    h.startprob_, h.transmat_, h.means_, h.covars_ = pi, A, mu, Sigma * 0.05
    assert post.loglik[0] == pytest.approx(h.score(X), rel=REL_LL)
