"""The recursions: block products and their scans, blocked vs batched."""

from __future__ import annotations

import numpy as np

from kinteach.hmm import recursions as rec
from kinteach.hmm import sweeps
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


def test_state_sweeps_equal_the_step_by_step_recursion():
    """Each state's bidiagonal solve reproduces the plain loop ``alpha_t = alpha_{t-1} A
    diag(b_t)`` (restarting from pi b at every sequence start) and ``beta_t = A diag(b_{t+1})
    beta_{t+1}`` (1 at every sequence end), unnormalised, on unequal sequences."""
    rng = np.random.default_rng(5)
    N, lengths = 4, np.array([60, 1, 25, 40])
    L = int(lengths.sum())
    Bs = rng.uniform(0.05, 1.0, (L, N))
    stay = rng.uniform(0.6, 0.95, N)
    A = np.diag(stay) + np.diag(1 - stay[:-1], 1)
    A[-1, -1] = 1.0
    pi = np.array([0.7, 0.3, 0.0, 0.0])
    starts = rec.sequence_starts(lengths)
    ends = starts + lengths - 1
    BsT = np.ascontiguousarray(Bs.T)
    Pd, Po = sweeps.transition_weights(BsT, A, starts)
    alpha, beta = sweeps.state_sweeps(BsT, Pd, Po, starts, ends, pi)
    a_ref, b_ref = np.empty((L, N)), np.empty((L, N))
    for s, n in zip(starts, lengths, strict=True):
        a_ref[s] = pi * Bs[s]
        for t in range(s + 1, s + n):
            a_ref[t] = (a_ref[t - 1] @ A) * Bs[t]
        b_ref[s + n - 1] = 1.0
        for t in range(s + n - 2, s - 1, -1):
            b_ref[t] = A @ (Bs[t + 1] * b_ref[t + 1])
    np.testing.assert_allclose(alpha.T, a_ref, rtol=AGREE, atol=1e-300)
    np.testing.assert_allclose(beta.T, b_ref, rtol=AGREE, atol=1e-300)


def test_band_solver_equals_the_plain_loop_for_every_state():
    """The BLAS dtbsv solve runs each state's forward and backward recurrence like the plain
    loop (to round-off), on the band of the state it is given."""
    rng = np.random.default_rng(3)
    N, L = 3, 40
    nPd = -rng.uniform(0, 1, (N, L - 1))
    b = rng.uniform(0, 1, L)
    solve = sweeps.BandSolver(nPd)
    for j in range(N):
        e = nPd[j]
        fwd, bwd = b.copy(), b.copy()
        for t in range(1, L):
            fwd[t] = b[t] - e[t - 1] * fwd[t - 1]
        for t in range(L - 2, -1, -1):
            bwd[t] = b[t] - e[t] * bwd[t + 1]
        x, y = b.copy(), b.copy()
        solve(j, x, forward=True)
        solve(j, y, forward=False)
        np.testing.assert_allclose(x, fwd, rtol=AGREE)
        np.testing.assert_allclose(y, bwd, rtol=AGREE)


def test_band_solver_writes_back_into_a_strided_x():
    """A non-contiguous x (which the BLAS wrapper copies) still receives the solution."""
    nPd = np.array([[-0.5, -0.25, -2.0]])
    x = np.zeros(8)
    x[::2] = [1.0, 2.0, 3.0, 4.0]
    sweeps.BandSolver(nPd)(0, x[::2], forward=True)
    np.testing.assert_array_equal(x[::2], [1.0, 2.5, 3.625, 11.25])


def test_importing_the_hmm_package_does_not_import_scipy_linalg():
    """kinteach.hmm stays light to import (scipy.linalg alone costs more than a learn)."""
    import subprocess
    import sys

    code = "import sys, kinteach.hmm; print('scipy.linalg' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
