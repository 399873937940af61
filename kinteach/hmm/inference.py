"""Forward-backward, log-likelihood and Viterbi for HMMs, vectorised over sequences and time.

All sequences are concatenated into one time axis of L samples; at the first sample of each
sequence the transition matrix is replaced by the "reset" ``1 pi^T`` (every state restarts
from pi), which makes the concatenated chain's posteriors exactly those of the independent
sequences ([Rabiner1989] multiple observations). The recursions are in
``kinteach.hmm.sweeps`` (tried first) and ``kinteach.hmm.recursions``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.hmm import recursions as rec
from kinteach.hmm import sweeps
from kinteach.hmm.emission import mixture_logpdf
from kinteach.hmm.recursions import sequence_starts
from kinteach.hmm.scratch import scratch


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
    if logB.shape[0] >= 3 and rec.is_left_to_right(A):
        post = _by_state_sweeps(logB, lengths, pi, A, end_state)
        if post is not None:
            return post
    if end_state:
        logB = end_in_last_state(logB, lengths)
    L, N = logB.shape
    starts = sequence_starts(lengths)
    reset = np.zeros(L, dtype=bool)
    reset[starts] = True
    m = _row_max(logB)  # (L,) per-sample shift, undone in the log-likelihood
    m = np.where(np.isfinite(m), m, 0.0)
    Bs = _exp_scaled(logB - m[:, None])  # (L, N) scaled emissions
    res = None
    if rec.is_left_to_right(A):
        if rec.blocked_is_cheaper(L, N, lengths):
            res = rec.blocked_alpha_beta(Bs, reset, pi, A)
        if res is None:
            res = rec.batched_alpha_beta(Bs, lengths, pi, A)
    ends = starts + lengths - 1
    if res is not None:
        alpha, c, beta = res
        g = alpha * beta
        gs = g @ np.ones(N)
        if not np.all(gs > rec.UNDERFLOW):  # forward and backward disagree beyond float64
            res = None
    if res is not None:
        gamma = g / gs[:, None]
        loglik = np.add.reduceat(np.log(c) + m, starts)
        W = Bs * beta  # (L, N): xi_t(i, j) ~ alpha_{t-1}(i) A_ij W_t(j)
        aprev = alpha[:-1]
        log_space = False
    else:
        la, lb = rec.log_alpha_beta(logB, reset, pi, A)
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
    if rec.is_left_to_right(A):
        aW = aprev * W1  # (L-1, N)
        x_d = aW * np.diagonal(A)  # (L-1, N): i -> i
        x_o = aprev[:, :-1] * W1[:, 1:] * np.diagonal(A, 1)  # (L-1, N-1): i -> i+1
        z = x_d @ np.ones(N) + x_o @ np.ones(N - 1)
        # per-sequence sums of x / z as one matmul with a (E, L-1) selector holding 1/z
        seq = np.repeat(np.arange(len(lengths)), lengths)[1:]  # sequence of each t
        sel = np.zeros((len(lengths), L - 1))
        inv_z = np.zeros(L - 1)
        np.divide(1.0, z, out=inv_z, where=(z > 0) & ~reset[1:])
        sel[seq, np.arange(L - 1)] = inv_z
        xd = sel @ x_d  # (E, N)
        xo = sel @ x_o  # (E, N-1)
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


def _by_state_sweeps(logB, lengths, pi, A, end_state: bool) -> Posterior | None:
    """forward_backward by ``sweeps.state_sweeps`` (left-to-right A), state-major.

    ``gamma_t = alpha_t beta_t / g_t`` with ``g_t = sum_j alpha_t(j) beta_t(j)`` (the same for
    every t of a sequence: its scaled likelihood ``P = sum_j alpha_T(j)``), ``xi`` summed per
    sequence from ``alpha_t(i) a_ij b_j(o_{t+1}) beta_{t+1}(j) / g_{t+1}`` ([Rabiner1989]
    eqs. 27, 37).
    gamma is returned as the (L, N) view of an (N, L) array. None where a sequence's scaled
    likelihood is below ``sweeps.SWEEP_FLOOR`` (the caller then renormalises per block).
    """
    L, N = logB.shape
    starts = sequence_starts(lengths)
    ends = starts + lengths - 1
    lBT = np.ascontiguousarray(logB.T)  # (N, L); no copy when logB is a state-major array's
    # transpose (as ``emission.gaussian_logpdf`` returns it)
    m = lBT.max(axis=0)  # (L,) per-sample shift, undone in the log-likelihood
    if end_state:
        m[ends] = lBT[-1, ends]  # the other states are ruled out at the last sample
    m[~np.isfinite(m)] = 0.0
    BsT = np.subtract(lBT, m)  # (N, L), made the scaled emissions b_j(o_t) / max_i b_i(o_t):
    if end_state:
        BsT[:-1, ends] = -np.inf  # end_in_last_state
    _exp_scaled(BsT)
    S = scratch  # arrays reused across EM iterations (none of them leaves this function)
    nPd, Po = sweeps.transition_weights(
        BsT, A, starts, out=(S("nPd", (N, L - 1)), S("Po", (N - 1, L - 1)))
    )
    with np.errstate(all="ignore"):
        alpha, beta = sweeps.state_sweeps(
            BsT, nPd, Po, starts, ends, pi, out=(S("alpha", (N, L)), S("beta", (N, L)))
        )
        g = np.multiply(alpha, beta, out=BsT)  # (N, L), BsT is not needed any more
        gs = g.sum(axis=0)  # (L,) = P(O^e) scaled, at every t of sequence e
    if not np.all((gs >= sweeps.SWEEP_FLOOR) & (gs <= 2.0)):  # False for NaN and inf too
        return None
    W = beta
    W /= gs  # (N, L) beta_t / g_t; per-t normalisation: the rows of gamma sum to 1 exactly
    gT = np.multiply(alpha, W, out=g)  # (N, L) gamma^T
    loglik = np.log(gs[ends]) + np.add.reduceat(m, starts)
    gsum = np.add.reduceat(gT, starts, axis=1)  # (N, E) per-sequence sums of gamma
    gamma_prev = gsum.T - gT[:, ends].T  # (E, N)
    # xi summed per sequence over the steps t -> t+1. Leaving j: xo_t(j) = alpha_t(j) Po_t(j)
    # beta_{t+1}(j+1) / g_{t+1} (0 across sequences; a zero last column lets reduceat run over
    # the sequence starts even when the last sequence has one sample). Staying in j: as
    # alpha_{t+1}(j) = Pd_t(j) alpha_t(j) + Po_t(j-1) alpha_t(j-1), xd_t(j) + xo_t(j-1) =
    # gamma_{t+1}(j), so sum xd(j) = sum_{t > first} gamma_t(j) - sum xo(j-1) (no pass).
    E = len(lengths)
    xi = np.zeros((E, N, N))
    i = np.arange(N)
    xd = gsum - gT[:, starts]  # (N, E) sums of gamma over each sequence's later samples
    if N > 1:
        xo = S("xo", (N - 1, L))
        xo[:, -1] = 0.0
        np.multiply(alpha[:-1, :-1], W[1:, 1:], out=xo[:, :-1])
        xo[:, :-1] *= Po
        xo_sum = np.add.reduceat(xo, starts, axis=1)  # (N-1, E)
        xd[1:] -= xo_sum
        xi[:, i[:-1], i[1:]] = xo_sum.T
    np.maximum(xd, 0.0, out=xd)  # round-off of a subtraction where a_jj = 0
    xi[:, i, i] = xd.T
    return Posterior(gT.T, xi, loglik, gamma_prev, False)


#: Scaled log-emissions below this are treated as exactly 0 (e^-600 ~ 1e-261 next to the most
#: likely state's 1): numpy's exp is ~100x slower where its result would be subnormal.
EXP_FLOOR = -600.0


def _exp_scaled(d: np.ndarray) -> np.ndarray:
    """exp(d) for d <= 0, in place, with exp(d) = 0 below EXP_FLOOR (fast: no subnormal
    results; the zeros by a multiply with the mask, which costs the same for any count)."""
    keep = d >= EXP_FLOOR  # False for NaN too, and NaN * 0 stays NaN
    np.maximum(d, EXP_FLOOR, out=d)
    np.exp(d, out=d)
    d *= keep
    return d


def _row_max(x: np.ndarray) -> np.ndarray:
    """x.max(axis=1) by columns (numpy's reduce over a short last axis is ~10x slower)."""
    m = x[:, 0].copy()
    for j in range(1, x.shape[1]):
        np.maximum(m, x[:, j], out=m)
    return m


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
