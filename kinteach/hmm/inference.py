"""Forward-backward, log-likelihood and Viterbi for HMMs, vectorised over sequences and time.

All sequences are concatenated into one time axis of L samples; at the first sample of each
sequence the transition matrix is replaced by the "reset" ``1 pi^T`` (every state restarts
from pi), which makes the concatenated chain's posteriors exactly those of the independent
sequences ([Rabiner1989] multiple observations).

The scaled forward recursion ``alpha_t = alpha_{t-1} M_t / c_t`` with ``M_t = A diag(b_t)`` is
computed blockwise: the products of the M_t inside blocks of K steps are formed for all blocks
at once, chained across blocks, then the exact scaled recursion is run inside every block at
once from the chained start. So there are about ``3K + 2L/K`` numpy steps instead of L. The
block boundaries are checked against the exact recursion; where they disagree (relative
underflow in a long product, or a zero scale), the log-space sequential recursion is used.
Block products are kept as row-normalised matrices with log row scales, so start states of
very different probability do not underflow against each other. Like every scaled
implementation, the scaled paths drop a state whose probability at some step is below ~1e-308
of the most probable one; where that leaves no state (forward and backward disagree beyond
float64) the log-space path is used, which is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.hmm.emission import mixture_logpdf

#: Block-boundary disagreement (on alphas normalised to sum 1) that triggers the log-space path.
BLOCK_CHECK_TOL = 1e-8
#: Steps per block (the exact recursion runs this many numpy steps; products of up to this
#: many M_t are formed without rescaling, so it is kept short).
BLOCK = 16
#: The sequential (batched) recursion renormalises every this many steps.
RESCALE = 8
#: A block's unnormalised alpha or beta sum below this means precision was lost: fall back.
UNDERFLOW = 1e-250


@dataclass(frozen=True, slots=True)
class Posterior:
    """Forward-backward results on concatenated sequences.

    Attributes:
        gamma: (L, N) ``gamma_i(t) = P(q_t = i | O)``, rows sum to 1.
        xi: (E, N, N) ``sum_t xi_ij(t)`` per sequence (transitions from t-1 to t inside it).
        loglik: (E,) ``log P(O^e | lambda)`` per sequence.
        gamma_prev: (E, N) ``sum_{t < T_e} gamma_i(t)`` per sequence (the denominator of A).
        log_space: True when the log-space fallback was used.
    """

    gamma: np.ndarray
    xi: np.ndarray
    loglik: np.ndarray
    gamma_prev: np.ndarray
    log_space: bool


def sequence_starts(lengths: np.ndarray) -> np.ndarray:
    """(E,) index of each sequence's first sample on the concatenated axis."""
    lengths = np.asarray(lengths, dtype=np.int64)
    return np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)


def _combine(Pa: np.ndarray, ra: np.ndarray, Pb: np.ndarray, rb: np.ndarray):
    """Product of matrices kept as row-normalised parts and log row scales.

    ``X = diag(exp(r)) P`` with the rows of P summing to 1 (or all zero where impossible).
    ``Xa Xb = diag(exp(ra)) Pa diag(exp(rb)) Pb``; the middle scales are absorbed row by row
    in log space, so rows of very different magnitude never underflow against each other.
    Shapes: P (n, N, N), r (n, N).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        W = np.log(Pa) + rb[:, None, :]  # (n, N, N): log Pa[r, j] + rb[j]
        mx = W.max(axis=2)  # (n, N)
        mxf = np.where(np.isfinite(mx), mx, 0.0)
        P = np.exp(W - mxf[..., None]) @ Pb
        sP = P.sum(axis=2)  # (n, N)
        pos = sP > 0
        P = np.where(pos[..., None], P / np.where(pos, sP, 1.0)[..., None], 0.0)
        r = np.where(pos, ra + mxf + np.log(np.where(pos, sP, 1.0)), -np.inf)
    return P, r


def prefix_products(P: np.ndarray, r: np.ndarray, reverse: bool = False):
    """Running products of (n, N, N) matrices in the (P, r) form of ``_combine``.

    ``reverse=False``: ``S[b] = X_0 X_1 ... X_b``; ``reverse=True``: ``S[b] = X_b ... X_{n-1}``.
    Work-efficient recursive doubling: about 2 log2(n) batched steps.
    """
    if reverse:
        S, rs = _prefix(P[::-1], r[::-1], swap=True)
        return S[::-1], rs[::-1]
    return _prefix(P, r, swap=False)


def _prefix(P, r, swap):
    n = P.shape[0]
    if n == 1:
        return P.copy(), r.copy()

    def comb(a, ra, b, rb):  # "a then b" in the order of the (possibly reversed) list
        return _combine(b, rb, a, ra) if swap else _combine(a, ra, b, rb)

    m = n // 2
    Sp, rp = _prefix(
        *comb(P[0 : 2 * m : 2], r[0 : 2 * m : 2], P[1 : 2 * m : 2], r[1 : 2 * m : 2]), swap
    )
    S, rs = np.empty_like(P), np.empty_like(r)
    S[0], rs[0] = P[0], r[0]
    S[1 : 2 * m : 2], rs[1 : 2 * m : 2] = Sp, rp
    k = (n - 1) // 2
    S[2::2], rs[2::2] = comb(Sp[:k], rp[:k], P[2::2], r[2::2])
    return S, rs


def _blocked_alpha_beta(Bs: np.ndarray, reset: np.ndarray, pi: np.ndarray, A: np.ndarray):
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
        lr = np.zeros((N, nb))  # log row scales
        for k in range(1, K):
            Q = P * adB[k][:, None, :]
            Q[1:] += P[:-1] * aoB[k][1:, None, :]
            if k in resets:
                b, v = resets[k]
                Q[:, :, b] = P[:, :, b].sum(axis=0)[None, :, :] * v[:, None, :]
            P = Q
            if k % 4 == 0 or k == K - 1:
                rs = P.sum(axis=0)  # (row, nb)
                P /= np.where(rs > 0, rs, 1.0)
                lr += np.log(rs)  # -inf: no path from that start state
        if K == 1:
            rs = P.sum(axis=0)
            P /= np.where(rs > 0, rs, 1.0)
            lr += np.log(rs)
        P = np.ascontiguousarray(P.transpose(2, 1, 0))  # (nb, row, col)
        lr = np.ascontiguousarray(lr.T)  # (nb, row)
        # 2. prefix and suffix products over blocks.
        S, rS = prefix_products(P, lr)  # S[b] ~ X_0 ... X_b
        _, rR = prefix_products(P, lr, reverse=True)  # ~ X_b ... X_{nb-1}; rows of R sum to 1
        a_start = np.empty((N, nb))  # ~ alpha just before block b
        a_start[:, 0] = 1.0
        wS = np.exp(rS[:-1] - rS[:-1].max(axis=1, keepdims=True))  # (nb-1, N)
        a_start[:, 1:] = np.einsum("br,brc->cb", wS, S[:-1])  # ones row vector times S[b-1]
        a_start /= a_start.sum(axis=0)
        v_end = np.empty((N, nb))  # ~ beta at the last step of block b
        v_end[:, -1] = 1.0
        v_end[:, :-1] = np.exp(rR[1:] - rR[1:].max(axis=1, keepdims=True)).T  # R[b+1] 1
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


def _batched_alpha_beta(Bs: np.ndarray, lengths: np.ndarray, pi: np.ndarray, A: np.ndarray):
    """As ``_blocked_alpha_beta``, by the sequential recursion over time with all sequences in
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


def _blocked_is_cheaper(L: int, N: int, lengths: np.ndarray) -> bool:
    """Cost model in ns, fitted on a 2-core x86 machine: the blocks cost ~30 ns per sample and
    state^2 (memory-bound passes) plus their scan and ~2 us per numpy call; the batched
    recursion ~10 us per time step plus ~130 ns per sequence-state per step."""
    K = min(BLOCK, max(1, int(np.sqrt(L))))
    nb = L / K
    blocked = 30 * L * N * N + 2 * nb * N**3 + 2000 * (10 * K + 8 * np.log2(nb + 1))
    batched = int(lengths.max()) * (10_000 + 130 * len(lengths) * N)
    return blocked < batched


def _is_left_to_right(A: np.ndarray) -> bool:
    N = A.shape[0]
    band = np.eye(N, dtype=bool) | np.eye(N, k=1, dtype=bool)
    return not np.any(A[~band] != 0.0)


def _log_alpha_beta(logB: np.ndarray, reset: np.ndarray, pi: np.ndarray, A: np.ndarray):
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


def end_in_last_state(logB: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """logB with every state but the last ruled out at each sequence's last sample.

    The left-to-right end constraint: inference then works with ``P(O, q_T = N)``, so every
    sequence runs through all states (a demo ends at the primitive's end).
    """
    ends = sequence_starts(lengths) + np.asarray(lengths) - 1
    out = logB.copy()
    out[ends, :-1] = -np.inf
    return out


def forward_backward(
    logB: np.ndarray,
    lengths: np.ndarray,
    pi: np.ndarray,
    A: np.ndarray,
    *,
    end_state: bool = False,
) -> Posterior:
    """Posteriors of the states for E sequences concatenated on one axis.

    Args:
        logB: (L, N) emission log-densities ``log b_i(o_t)``, L = sum of lengths.
        lengths: (E,) samples per sequence.
        pi: (N,) initial probabilities; A: (N, N) transition matrix.
        end_state: require every sequence to end in the last state (``end_in_last_state``);
            the default is the plain HMM likelihood (as hmmlearn's).
    """
    lengths = np.asarray(lengths, dtype=np.int64)
    if end_state:
        logB = end_in_last_state(logB, lengths)
    L, N = logB.shape
    starts = sequence_starts(lengths)
    reset = np.zeros(L, dtype=bool)
    reset[starts] = True
    m = logB.max(axis=1)  # (L,) per-sample shift, undone in the log-likelihood
    m = np.where(np.isfinite(m), m, 0.0)
    Bs = np.exp(logB - m[:, None])  # (L, N) scaled emissions
    res = None
    if _is_left_to_right(A):
        if _blocked_is_cheaper(L, N, lengths):
            res = _blocked_alpha_beta(Bs, reset, pi, A)
        else:
            res = _batched_alpha_beta(Bs, lengths, pi, A)
    ends = starts + lengths - 1
    if res is not None:
        alpha, c, beta = res
        g = alpha * beta
        gs = g @ np.ones(N)
        if not np.all(gs > UNDERFLOW):  # forward and backward disagree beyond float64
            res = None
    if res is not None:
        gamma = g / gs[:, None]
        loglik = np.add.reduceat(np.log(c) + m, starts)
        W = Bs * beta  # (L, N): xi_t(i, j) ~ alpha_{t-1}(i) A_ij W_t(j)
        aprev = alpha[:-1]
        log_space = False
    else:
        la, lb = _log_alpha_beta(logB, reset, pi, A)
        lg = la + lb
        lg -= lg.max(axis=1, keepdims=True)
        g = np.exp(lg)
        gamma = g / g.sum(axis=1, keepdims=True)
        prev_total = np.concatenate(([0.0], _lse(la[ends[:-1]], axis=1)))
        loglik = _lse(la[ends], axis=1) - prev_total
        lw = logB + lb
        lw -= lw.max(axis=1, keepdims=True)
        W = np.exp(lw)
        lap = la[:-1] - la[:-1].max(axis=1, keepdims=True)
        aprev = np.exp(lap)
        log_space = True
    # xi_t(i, j) for the transition t-1 -> t, t = 1..L-1, zero where t restarts a sequence.
    W1 = W[1:]  # (L-1, N)
    if _is_left_to_right(A):
        x_d = aprev * np.diagonal(A) * W1  # (L-1, N): i -> i
        x_o = aprev[:, :-1] * np.diagonal(A, 1) * W1[:, 1:]  # (L-1, N-1): i -> i+1
        z = x_d @ np.ones(N) + x_o @ np.ones(N - 1)
        z = np.where(reset[1:] | (z <= 0), np.inf, z)[:, None]
        xd = np.add.reduceat(np.vstack([np.zeros((1, N)), x_d / z]), starts)  # (E, N)
        xo = np.add.reduceat(np.vstack([np.zeros((1, N - 1)), x_o / z]), starts)
        E = len(lengths)
        xi = np.zeros((E, N, N))
        i = np.arange(N)
        xi[:, i, i] = xd
        xi[:, i[:-1], i[1:]] = xo
    else:
        z = np.einsum("tj,tj->t", aprev @ A, W1)
        Wz = np.where((reset[1:] | (z <= 0))[:, None], 0.0, W1 / np.where(z > 0, z, 1.0)[:, None])
        xi = np.stack(
            [
                A * (aprev[s : s + n - 1].T @ Wz[s : s + n - 1])
                for s, n in zip(starts, lengths, strict=True)
            ]
        )
    gamma_prev = np.add.reduceat(gamma, starts) - gamma[ends]
    return Posterior(gamma, xi, loglik, gamma_prev, log_space)


def _lse(x: np.ndarray, axis: int) -> np.ndarray:
    m = x.max(axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    return np.squeeze(m, axis) + np.log(np.exp(x - m).sum(axis=axis))


def viterbi_paths(
    logB: np.ndarray,
    lengths: np.ndarray,
    pi: np.ndarray,
    A: np.ndarray,
    *,
    end_state: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Most likely state path of every sequence (log-space max-product, sequences in parallel).

    Returns the concatenated (L,) int path and the (E,) log-probability of each best path.
    Ties go to the lowest state index (as in hmmlearn). ``end_state`` as in forward_backward.
    """
    lengths = np.asarray(lengths, dtype=np.int64)
    if end_state:
        logB = end_in_last_state(logB, lengths)
    starts = sequence_starts(lengths)
    E, Tmax, N = len(lengths), int(lengths.max()), logB.shape[1]
    with np.errstate(divide="ignore"):
        logA, logpi = np.log(A), np.log(pi)
    idx = np.minimum(np.arange(Tmax)[None, :], lengths[:, None] - 1) + starts[:, None]  # (E, T)
    lB = logB[idx]  # (E, Tmax, N), padded by repeating the last sample
    delta = logpi + lB[:, 0]  # (E, N)
    psi = np.zeros((E, Tmax, N), dtype=np.int64)
    final = np.empty((E, N))
    done = lengths == 1
    final[done] = delta[done]
    for t in range(1, Tmax):
        x = delta[:, :, None] + logA  # (E, N_from, N_to)
        psi[:, t] = np.argmax(x, axis=1)
        delta = np.take_along_axis(x, psi[:, t][:, None, :], axis=1)[:, 0] + lB[:, t]
        now = lengths == t + 1
        final[now] = delta[now]
    path = np.empty(int(lengths.sum()), dtype=np.int64)
    score = final.max(axis=1)
    for e in range(E):
        q = int(np.argmax(final[e]))
        s, n = int(starts[e]), int(lengths[e])
        for t in range(n - 1, -1, -1):
            path[s + t] = q
            q = int(psi[e, t, q])
    return path, score


def spatial_logB(model, X: np.ndarray) -> np.ndarray:
    """(T, N) state log-densities of spatial samples X (T, D) under the model's spatial blocks."""
    smu, ssS = model.spatial()
    logB, _ = mixture_logpdf(np.asarray(X, dtype=float), model.weights, smu, ssS)
    return logB


def loglikelihood(model, X: np.ndarray) -> float:
    """``log P(X | pi, A, spatial emissions)`` of one sequence X (T, D), in nats."""
    X = np.asarray(X, dtype=float)
    post = forward_backward(
        spatial_logB(model, X), np.array([len(X)]), model.initial, model.transition
    )
    return float(post.loglik[0])


def posterior(model, X: np.ndarray) -> Posterior:
    """Forward-backward of one sequence X (T, D): gamma (T, N) and summed xi (1, N, N)."""
    X = np.asarray(X, dtype=float)
    return forward_backward(
        spatial_logB(model, X), np.array([len(X)]), model.initial, model.transition
    )


def viterbi(model, X: np.ndarray) -> np.ndarray:
    """(T,) most likely state path of one sequence X (T, D) under the spatial emissions."""
    X = np.asarray(X, dtype=float)
    path, _ = viterbi_paths(
        spatial_logB(model, X), np.array([len(X)]), model.initial, model.transition
    )
    return path
