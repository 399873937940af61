"""The recursions: block products and their scans, blocked vs batched."""

from __future__ import annotations

import numpy as np

from kinteach.hmm import recursions as rec
from kinteach.hmm.emission import gaussian_logpdf

AGREE = 1e-10  # two exact float64 evaluations of the same posteriors


def test_prefix_and_suffix_products_equal_sequential_products():
    """prefix_products / suffix_products give the running products (up to normalisation)."""
    rng = np.random.default_rng(1)
    for n in (1, 2, 5, 8, 13):
        P = rng.uniform(0.1, 1.0, (n, 3, 3))
        S, R = rec.prefix_products(P), rec.suffix_products(P)
        for b in range(n):
            fwd = np.linalg.multi_dot([np.eye(3), *P[: b + 1]])
            bwd = np.linalg.multi_dot([np.eye(3), *P[b:]])
            np.testing.assert_allclose(S[b] / S[b].sum(), fwd / fwd.sum(), rtol=1e-12)
            np.testing.assert_allclose(R[b] / R[b].sum(), bwd / bwd.sum(), rtol=1e-12)


def test_blocked_and_batched_recursions_agree():
    """The blocked and the batched recursion give the same alphas, scales and betas on
    sequences of unequal length (including one shorter than a block)."""
    rng = np.random.default_rng(4)
    N, lengths = 5, np.array([230, 3, 97, 150])
    L = int(lengths.sum())
    mu = rng.standard_normal((N, 2))
    X = mu[np.sort(rng.integers(0, N, L))] + 0.5 * rng.standard_normal((L, 2))
    logB = gaussian_logpdf(X, mu, np.tile(np.eye(2), (N, 1, 1)))
    Bs = np.exp(logB - logB.max(axis=1, keepdims=True))
    stay = rng.uniform(0.7, 0.95, N)
    A = np.diag(stay) + np.diag(1 - stay[:-1], 1)
    A[-1, -1] = 1.0
    pi = np.eye(N)[0]
    reset = np.zeros(L, dtype=bool)
    reset[rec.sequence_starts(lengths)] = True
    a1, c1, b1 = rec.blocked_alpha_beta(Bs, reset, pi, A)
    a2, c2, b2 = rec.batched_alpha_beta(Bs, lengths, pi, A)
    np.testing.assert_allclose(a1, a2, atol=AGREE)
    np.testing.assert_allclose(np.log(c1), np.log(c2), atol=AGREE)
    np.testing.assert_allclose(
        b1 / b1.sum(1, keepdims=True), b2 / b2.sum(1, keepdims=True), atol=AGREE
    )
