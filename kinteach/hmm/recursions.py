"""The scaled forward and backward recursions behind ``inference.forward_backward``.

All sequences are concatenated into one time axis of L samples; at the first sample of each
sequence the transition matrix is replaced by the "reset" ``1 pi^T`` (every state restarts
from pi), which makes the concatenated chain's posteriors exactly those of the independent
sequences ([Rabiner1989] multiple observations).

The scaled forward recursion ``alpha_t = alpha_{t-1} M_t / c_t`` with ``M_t = A diag(b_t)`` is
computed blockwise: the products of the M_t inside blocks of K steps are formed for all blocks
at once, chained across blocks, then the exact scaled recursion is run inside every block at
once from the chained start. So there are about ``3K + 2L/K`` numpy steps instead of L. The
block boundaries are checked against the exact recursion (they disagree where a long
product underflowed relative to its largest entry).
Where the blocks fail their checks, the batched recursion below is tried, then the log-space
one. Like every scaled implementation, the scaled paths drop a state whose probability at some
step is below ~1e-308 of the most probable one; where that leaves no state (forward and
backward disagree beyond float64) the log-space path is used, which is exact.

For many sequences or many states the blocks cost more (N^2 work per sample, N^3 per block in
the scan) than the plain recursion over time with all sequences in parallel
(``batched_alpha_beta``); ``blocked_is_cheaper`` picks one by a cost model.

``inference`` tries ``kinteach.hmm.sweeps`` first (one bidiagonal solve per state, exact where
the likelihoods stay above float64's range); these recursions are its fall-backs.
"""

from __future__ import annotations

import numpy as np

#: Block-boundary disagreement (on alphas normalised to sum 1) that triggers the log-space path.
BLOCK_CHECK_TOL = 1e-8
#: Steps per block (the exact recursion runs this many numpy steps; products of up to this
#: many M_t are formed without rescaling, so it is kept short).
BLOCK = 16
#: The sequential (batched) recursion renormalises every this many steps.
RESCALE = 8
#: A block's unnormalised alpha or beta sum below this means precision was lost: fall back.
UNDERFLOW = 1e-250


def sequence_starts(lengths: np.ndarray) -> np.ndarray:
    """(E,) index of each sequence's first sample on the concatenated axis."""
    lengths = np.asarray(lengths, dtype=np.int64)
    return np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)


def _normalised(P: np.ndarray) -> np.ndarray:
    return P / P.sum(axis=(1, 2))[:, None, None]


def prefix_products(P: np.ndarray) -> np.ndarray:
    """``S[b] ~ P_0 P_1 ... P_b`` for (n, N, N) matrices, each normalised to sum 1.

    Work-efficient recursive doubling: pair products, recurse on the n/2 pairs, then fill in
    the even prefixes: about 2 log2(n) batched matmuls in all.
    """
    n = P.shape[0]
    if n == 1:
        return P.copy()
    m = n // 2
    Sp = prefix_products(_normalised(P[0 : 2 * m : 2] @ P[1 : 2 * m : 2]))  # S[2j+1]
    S = np.empty_like(P)
    S[0] = P[0]
    S[1 : 2 * m : 2] = Sp
    S[2::2] = _normalised(Sp[: (n - 1) // 2] @ P[2::2])
    return S


def suffix_products(P: np.ndarray) -> np.ndarray:
    """``R[b] ~ P_b ... P_{n-1}``, through ``(P_b ... P_{n-1})^T = P_{n-1}^T ... P_b^T``."""
    return prefix_products(P[::-1].transpose(0, 2, 1))[::-1].transpose(0, 2, 1)


def blocked_alpha_beta(Bs: np.ndarray, reset: np.ndarray, pi: np.ndarray, A: np.ndarray):
    """Scaled alpha (L, N), scales c (L,), backward directions (L, N), or None on failure.

    A must be left-to-right (bidiagonal), so every step is two multiply-adds per state.
    Blocks of K steps tile the concatenated axis; the few steps that restart a sequence are
    patched in place (the rank-one ``1 pi^T diag(b)``).
    """
    L, N = Bs.shape
    K = min(BLOCK, max(1, int(np.sqrt(L))))
    nb = -(-L // K)
    Lp = nb * K
    ad = np.diagonal(A)  # (N,) a_jj
    ao = np.concatenate(([0.0], np.diagonal(A, 1)))  # (N,) a_{j-1,j} at j
    adB = np.ones((Lp, N))
    aoB = np.zeros((Lp, N))
    np.multiply(ad, Bs, out=adB[:L])
    np.multiply(ao, Bs, out=aoB[:L])
    # Layout (step, state, block): the blocks are the fast axis, so every numpy op below is
    # a contiguous pass over all blocks at once. Padding after L is the identity.
    adB = np.ascontiguousarray(adB.reshape(nb, K, N).transpose(1, 2, 0))  # (K, N, nb)
    aoB = np.ascontiguousarray(aoB.reshape(nb, K, N).transpose(1, 2, 0))
    r = np.flatnonzero(reset)
    rk, rb = r % K, r // K  # step and block of each reset
    piB = pi[:, None] * Bs[r].T  # (N, R)
    resets = {k: (rb[rk == k], piB[:, rk == k]) for k in np.unique(rk)}
    with np.errstate(all="ignore"):
        # 1. product of each block's M_t = A diag(b_t), P[col, row, block] (renormalised).
        P = np.zeros((N, N, nb))
        i = np.arange(N)
        P[i, i] = adB[0]
        P[i[1:], i[:-1]] = aoB[0, 1:]
        if 0 in resets:
            b, v = resets[0]
            P[:, :, b] = v[:, None, :]  # 1 pi^T diag(b)
        for k in range(1, K):
            Q = P * adB[k][:, None, :]
            Q[1:] += P[:-1] * aoB[k][1:, None, :]
            if k in resets:
                b, v = resets[k]
                Q[:, :, b] = P[:, :, b].sum(axis=0)[None, :, :] * v[:, None, :]
            P = Q
            if k % 4 == 0:
                P /= P.sum(axis=(0, 1))
        P = _normalised(np.ascontiguousarray(P.transpose(2, 1, 0)))  # (nb, row, col)
        # 2. prefix and suffix products over blocks.
        S = prefix_products(P)  # S[b] ~ P_0 ... P_b
        R = suffix_products(P)  # R[b] ~ P_b ... P_{nb-1}
        a_start = np.empty((N, nb))  # ~ alpha just before block b
        a_start[:, 0] = 1.0
        a_start[:, 1:] = S[:-1].sum(axis=1).T  # ones row vector times S[b-1]
        a_start /= a_start.sum(axis=0)
        v_end = np.empty((N, nb))  # ~ beta at the last step of block b
        v_end[:, -1] = 1.0
        v_end[:, :-1] = R[1:].sum(axis=2).T  # R[b+1] times the ones vector
        v_end /= v_end.sum(axis=0)
        # 3. exact recursions inside all blocks at once, unnormalised (the sums are checked
        #    against underflow), normalised afterwards.
        alpha = np.empty((K + 1, N, nb))
        alpha[0] = a_start
        for k in range(K):
            a = alpha[k]
            v = alpha[k + 1]
            np.multiply(a, adB[k], out=v)
            v[1:] += a[:-1] * aoB[k, 1:]
            if k in resets:
                b, pv = resets[k]
                v[:, b] = a[:, b].sum(axis=0) * pv
        s = alpha.sum(axis=1)  # (K+1, nb)
        c = s[1:] / s[:-1]  # scale of each step
        alpha_n = alpha[1:] / s[1:, None, :]
        beta = np.empty((K + 1, N, nb))
        beta[K] = v_end
        for k in range(K - 1, -1, -1):
            w = beta[k + 1]
            u = beta[k]
            np.multiply(adB[k], w, out=u)
            u[:-1] += aoB[k, 1:] * w[1:]
            if k in resets:
                b, pv = resets[k]
                u[:, b] = (pv * w[:, b]).sum(axis=0)
        sb = beta.sum(axis=1)
        b_prev_end = beta[0] / sb[0]  # ~ beta at the last step of block b-1
        beta_n = beta[1:] / sb[1:, None, :]
    ok = (
        np.all(np.isfinite(alpha_n))
        and np.all(np.isfinite(beta_n))
        and s.min() > UNDERFLOW
        and sb.min() > UNDERFLOW
    )
    if ok and nb > 1:
        ok = np.abs(alpha_n[-1, :, :-1] - a_start[:, 1:]).max() <= BLOCK_CHECK_TOL and (
            np.abs(b_prev_end[:, 1:] - v_end[:, :-1]).max() <= BLOCK_CHECK_TOL
        )
    if not ok:
        return None
    out_a = alpha_n.transpose(2, 0, 1).reshape(Lp, N)[:L]
    out_b = beta_n.transpose(2, 0, 1).reshape(Lp, N)[:L]
    out_c = c.T.reshape(Lp)[:L]
    return out_a, out_c, out_b


def batched_alpha_beta(Bs: np.ndarray, lengths: np.ndarray, pi: np.ndarray, A: np.ndarray):
    """As ``blocked_alpha_beta``, by the sequential recursion over time with all sequences in
    parallel (padded; padding is the identity). Cheaper than the blocks for many sequences or
    many states (the block products cost N^2 per sample, their scan N^3 per block)."""
    L, N = Bs.shape
    E, T = len(lengths), int(lengths.max())
    starts = sequence_starts(lengths)
    tt = np.arange(T)
    pad = tt[:, None] >= lengths[None, :]  # (T, E)
    pos = np.where(pad, 0, starts[None, :] + tt[:, None])  # (T, E)
    Bb = Bs[pos].transpose(0, 2, 1)  # (T, N, E)
    ad = np.diagonal(A)[None, :, None]
    ao = np.concatenate(([0.0], np.diagonal(A, 1)))[None, :, None]
    adB = np.where(pad[:, None, :], 1.0, ad * Bb)
    aoB = np.where(pad[:, None, :], 0.0, ao * Bb)
    raw = {}
    with np.errstate(all="ignore"):
        alpha = np.empty((T, N, E))
        alpha[0] = pi[:, None] * Bb[0]
        for t in range(1, T):
            a, v = alpha[t - 1], alpha[t]
            np.multiply(a, adB[t], out=v)
            v[1:] += a[:-1] * aoB[t, 1:]
            if t % RESCALE == 0:
                raw[t] = v.sum(axis=0)
                v /= raw[t]
        s_fin = alpha.sum(axis=1)  # (T, E)
        s_raw = s_fin.copy()
        for t, v in raw.items():
            s_raw[t] = v
        c = np.empty((T, E))
        c[0] = s_raw[0]
        c[1:] = s_raw[1:] / s_fin[:-1]
        alpha /= s_fin[:, None, :]
        beta = np.empty((T, N, E))
        beta[T - 1] = 1.0
        for t in range(T - 2, -1, -1):
            w, u = beta[t + 1], beta[t]
            np.multiply(adB[t + 1], w, out=u)
            u[:-1] += aoB[t + 1, 1:] * w[1:]
            if t % RESCALE == 0:
                u /= u.sum(axis=0)
        sb = beta.sum(axis=1)
        beta /= sb[:, None, :]
    ok = (
        np.all(np.isfinite(alpha))
        and np.all(np.isfinite(beta))
        and min(s_raw.min(), s_fin.min()) > UNDERFLOW
        and sb.min() > UNDERFLOW
    )
    if not ok:
        return None
    valid = ~pad
    idx = pos[valid]
    out_a = np.empty((L, N))
    out_b = np.empty((L, N))
    out_c = np.empty(L)
    out_a[idx] = alpha.transpose(0, 2, 1)[valid]
    out_b[idx] = beta.transpose(0, 2, 1)[valid]
    out_c[idx] = c[valid]
    return out_a, out_c, out_b


def blocked_is_cheaper(L: int, N: int, lengths: np.ndarray) -> bool:
    """Cost model in ns, fitted on a 2-core x86 machine: the blocks cost ~30 ns per sample and
    state^2 (memory-bound passes) plus their scan and ~2 us per numpy call; the batched
    recursion ~10 us per time step plus ~130 ns per sequence-state per step."""
    K = min(BLOCK, max(1, int(np.sqrt(L))))
    nb = L / K
    blocked = 30 * L * N * N + 2 * nb * N**3 + 2000 * (10 * K + 8 * np.log2(nb + 1))
    batched = int(lengths.max()) * (10_000 + 130 * len(lengths) * N)
    return blocked < batched


def is_left_to_right(A: np.ndarray) -> bool:
    """True when ``a_ij = 0`` unless ``j in {i, i+1}`` (A bidiagonal)."""
    off = np.array(A, dtype=float)  # (N, N) copy
    i = np.arange(off.shape[0])
    off[i, i] = 0.0
    off[i[:-1], i[1:]] = 0.0
    return not off.any()


def log_alpha_beta(logB: np.ndarray, reset: np.ndarray, pi: np.ndarray, A: np.ndarray):
    """Log-space sequential recursion: log alpha (L, N), log beta (L, N)."""
    L, N = logB.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        return _log_alpha_beta_loop(logB, reset, np.log(pi), np.log(A))


def _log_alpha_beta_loop(logB, reset, logpi, logA):
    L, N = logB.shape
    la = np.empty((L, N))
    lb = np.empty((L, N))
    for t in range(L):
        if reset[t]:  # restart from pi, carrying the log-probability of the sequences before
            if t == 0:
                la[t] = logpi + logB[t]
            else:
                m = la[t - 1].max()
                la[t] = logpi + logB[t] + m + np.log(np.exp(la[t - 1] - m).sum())
        else:
            x = la[t - 1][:, None] + logA  # (N, N)
            m = x.max(axis=0)
            mf = np.where(np.isfinite(m), m, 0.0)
            la[t] = logB[t] + mf + np.log(np.exp(x - mf).sum(axis=0))
    lb[L - 1] = 0.0
    for t in range(L - 2, -1, -1):
        if reset[t + 1]:
            y = logpi + logB[t + 1] + lb[t + 1]
            m = y.max()
            lb[t] = m + np.log(np.exp(y - m).sum())
        else:
            y = logA + (logB[t + 1] + lb[t + 1])[None, :]  # (N, N)
            m = y.max(axis=1)
            mf = np.where(np.isfinite(m), m, 0.0)
            lb[t] = mf + np.log(np.exp(y - mf[:, None]).sum(axis=1))
    return la, lb
