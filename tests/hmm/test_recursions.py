"""The recursions: products in (P, r) form, blocked vs batched vs log-space."""

from __future__ import annotations

import numpy as np

from kinteach.hmm import recursions as rec
from kinteach.hmm.emission import gaussian_logpdf

AGREE = 1e-10  # two exact float64 evaluations of the same posteriors


def test_prefix_products_equal_sequential_products():
    """prefix_products gives the running products, forward and reversed, for any n; matrices
    are row-normalised parts with log row scales, and scales of e^-1000 do not underflow
    (the rows' scales spread by e^300, so no term of a product is below float64's range)."""
    rng = np.random.default_rng(1)
    for n in (1, 2, 5, 8, 13):
        X = np.triu(rng.uniform(0.1, 1.0, (n, 3, 3)))
        r0 = rng.uniform(-300.0, 0.0, (n, 3)) - 700.0  # log row scales far below float64's
        P = X / X.sum(axis=2, keepdims=True)
        lr = np.log(X.sum(axis=2)) + r0
        S, rS = rec.prefix_products(P, lr)
        R, rR = rec.prefix_products(P, lr, reverse=True)
        np.testing.assert_allclose(P.sum(axis=2), 1.0, atol=1e-12)
        # compare in log space: log X_0...X_b = row scales + log of the normalised product
        run_P, run_r = P[:1], lr[:1]
        for b in range(n):
            if b:
                run_P, run_r = rec._combine(run_P, run_r, P[b : b + 1], lr[b : b + 1])
            np.testing.assert_allclose(S[b], run_P[0], rtol=1e-10, atol=1e-12)
            np.testing.assert_allclose(rS[b], run_r[0], rtol=1e-12)
        back_P, back_r = P[-1:], lr[-1:]
        for b in range(n - 1, -1, -1):
            if b < n - 1:
                back_P, back_r = rec._combine(P[b : b + 1], lr[b : b + 1], back_P, back_r)
            np.testing.assert_allclose(R[b], back_P[0], rtol=1e-10, atol=1e-12)
            np.testing.assert_allclose(rR[b], back_r[0], rtol=1e-12)


def test_combine_is_the_matrix_product():
    """_combine of two (P, r) pairs equals diag(e^ra) Pa diag(e^rb) Pb in ordinary numbers."""
    rng = np.random.default_rng(2)
    Xa, Xb = np.triu(rng.uniform(0.1, 1, (2, 4, 4)))
    ra, rb = rng.uniform(-3, 3, (2, 4))
    Pa, Pb = Xa / Xa.sum(1, keepdims=True), Xb / Xb.sum(1, keepdims=True)
    la, lb = np.log(Xa.sum(1)) + ra, np.log(Xb.sum(1)) + rb
    P, r = rec._combine(Pa[None], la[None], Pb[None], lb[None])
    want = np.diag(np.exp(ra)) @ Xa @ np.diag(np.exp(rb)) @ Xb
    np.testing.assert_allclose(np.exp(r[0])[:, None] * P[0], want, rtol=1e-12)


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
