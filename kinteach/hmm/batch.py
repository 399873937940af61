"""Batch learning of a primitive from demonstrations ([Lee2011] IV-A, [Saveriano2015] III-A).

1. Time-ordered start: every demo is cut into N equal time segments; segment i of every demo
   starts state i (for M > 1, a state's samples are split in time order into M groups, or by
   a k-means seeded from ``rng``). A starts with the mean segment length: ``a_ii = 1 - 1/d``.
2. Weighted multi-sequence Baum-Welch on the spatial data (``kinteach.hmm.em``), ridge in the
   data's units in every M-step, empty states re-seeded from their start segment (reported),
   relative tolerance, a fall of the likelihood reported and not counted as convergence.
   Every demo starts in state 1 (pi = e_1) and is required to end in state N (the
   left-to-right end constraint), so every demo runs through all states in order.
3. The Viterbi path of every sequence (with the same end constraint); the samples each state
   owns give tmu, ttS and tsS (``kinteach.hmm.temporal``), weighted by the sequence weights;
   the joint Sigma made PD.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinteach.hmm._errors import HMMInputError
from kinteach.hmm.blend import segment_bounds, smooth_weights
from kinteach.hmm.borders import fitted_borders
from kinteach.hmm.em import SpatialParams, baum_welch, e_step, ridge
from kinteach.hmm.inference import forward_backward, viterbi_paths
from kinteach.hmm.lines import blended_lines, line_gaussian
from kinteach.hmm.model import HMM
from kinteach.hmm.phase import phase_gaussians
from kinteach.hmm.temporal import EMPTY_WEIGHT, joint_covariance, temporal_stats

#: k-means iterations for the M > 1 start.
KMEANS_ITER = 10


@dataclass(frozen=True, slots=True)
class FitReport:
    """How a fit went.

    Attributes:
        log_likelihoods: ``sum_e w^e log P(O^e, q_T = N | lambda_k)`` [nats] for the parameters
            of each EM iteration k (spatial data; every demo ends in the last state, see
            ``kinteach.hmm.em``), the last entry for the spatial parameters returned.
            ``kinteach.hmm.loglikelihood`` gives the plain ``log P(O | lambda)`` (as hmmlearn).
        iterations: M-steps done.
        converged: the relative tolerance was met (``|F_k - F_{k-1}| <= tol |F_k|`` on the
            objective F below).
        fell: the objective fell at some iteration (reported, never taken as convergence).
        fall_iteration: the first k with ``F_k < F_{k-1}``, or None.
        reseeded: states re-seeded because a component went empty.
        objectives: the quantity EM maximises per iteration: log-likelihood plus the ridge's
            log-prior (``kinteach.hmm.em.log_prior``); tolerance and falls are judged on it.
    """

    log_likelihoods: tuple[float, ...]
    iterations: int
    converged: bool
    fell: bool
    fall_iteration: int | None
    reseeded: tuple[int, ...]
    objectives: tuple[float, ...] = ()


@dataclass(frozen=True, slots=True)
class Pooled:
    """Sequences on one concatenated axis: t (L,) from each start [s], X (L, D), lengths (E,),
    seq_w (E,) sequence weights, dt the median sample period [s]."""

    t: np.ndarray
    X: np.ndarray
    lengths: np.ndarray
    seq_w: np.ndarray
    dt: float


def pool(sequences: Sequence[tuple[np.ndarray, np.ndarray]], weights=None) -> Pooled:
    """Validate and concatenate ``[(t (T,), X (T, D)), ...]``; t is shifted to start at 0."""
    if len(sequences) == 0:
        raise HMMInputError("no sequences given")
    ts, Xs = [], []
    D = None
    for e, (t, X) in enumerate(sequences):
        t = np.asarray(t, dtype=float)
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[:, None]
        if t.ndim != 1 or X.ndim != 2 or X.shape[0] != t.shape[0] or t.shape[0] < 2:
            raise HMMInputError(
                f"sequence {e}: need t (T,) and X (T, D) with T >= 2, got {t.shape} and {X.shape}"
            )
        if D is None:
            D = X.shape[1]
        if X.shape[1] != D:
            raise HMMInputError(f"sequence {e} has {X.shape[1]} dims, sequence 0 has {D}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(X))):
            raise HMMInputError(f"sequence {e} contains NaN or inf")
        if np.any(np.diff(t) <= 0):
            raise HMMInputError(f"sequence {e}: t must be strictly increasing")
        ts.append(t - t[0])
        Xs.append(X)
    E = len(ts)
    w = np.ones(E) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (E,) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise HMMInputError(f"weights must be {E} finite values >= 0 with a positive sum")
    dt = float(np.median(np.concatenate([np.diff(t) for t in ts])))
    lengths = np.array([len(t) for t in ts], dtype=np.int64)
    return Pooled(np.concatenate(ts), np.vstack(Xs), lengths, w, dt)


def _segments(data: Pooled, N: int) -> np.ndarray:
    """(L,) start state of every sample: its demo cut into N equal time segments."""
    seg = []
    starts = np.concatenate(([0], np.cumsum(data.lengths)[:-1]))
    for s, n in zip(starts, data.lengths, strict=True):
        t = data.t[s : s + n]
        seg.append(np.minimum((N * t / t[-1]).astype(np.int64), N - 1))
    return np.concatenate(seg)


def _components(data: Pooled, seg: np.ndarray, N: int, M: int, rng) -> np.ndarray:
    """(L,) start component of every sample within its start state."""
    comp = np.zeros(len(seg), dtype=np.int64)
    if M == 1:
        return comp
    for i in range(N):
        idx = np.flatnonzero(seg == i)
        if rng is None:  # time order within the state
            order = np.argsort(data.t[idx], kind="stable")
            comp[idx[order]] = np.minimum(np.arange(len(idx)) * M // len(idx), M - 1)
            continue
        Xi = data.X[idx]
        centres = Xi[rng.choice(len(idx), size=M, replace=False)]
        for _ in range(KMEANS_ITER):
            lab = np.argmin(((Xi[:, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
            for m in range(M):
                if np.any(lab == m):
                    centres[m] = Xi[lab == m].mean(axis=0)
        comp[idx] = lab
    return comp


def _weighted_gaussian(X, w, r):
    W = w.sum()
    mu = w @ X / W
    dX = X - mu
    return mu, (dX * w[:, None]).T @ dX / W + np.diag(r)


def initial_params(data: Pooled, N: int, M: int, r: np.ndarray, rng=None):
    """Time-ordered start: (SpatialParams, reseed function) from N equal time segments."""
    if np.any(data.lengths < N):
        raise HMMInputError(f"every sequence needs at least n_states={N} samples")
    seg = _segments(data, N)
    comp = _components(data, seg, N, M, rng)
    w_t = np.repeat(data.seq_w, data.lengths)
    D = data.X.shape[1]
    mu = np.empty((N, M, D))
    Sigma = np.empty((N, M, D, D))
    c = np.empty((N, M))
    for i in range(N):
        for m in range(M):
            sel = (seg == i) & (comp == m)
            if not np.any(sel & (w_t > 0)):
                sel = seg == i
            wi = np.where(sel, w_t, 0.0)
            if wi.sum() <= 0:
                wi = sel.astype(float)
            mu[i, m], Sigma[i, m] = _weighted_gaussian(data.X, wi, r)
            c[i, m] = wi.sum()
    c /= c.sum(axis=1, keepdims=True)
    d = max(float(data.seq_w @ data.lengths / data.seq_w.sum()) / N, 1.0 + 1e-9)
    A = np.diag(np.full(N, 1.0 - 1.0 / d)) + np.diag(np.full(N - 1, 1.0 / d), 1)
    A[-1, -1] = 1.0
    pi = np.zeros(N)
    pi[0] = 1.0
    mu0, Sigma0 = mu.copy(), Sigma.copy()

    def reseed(i: int, m: int):
        return mu0[i, m], Sigma0[i, m]

    return SpatialParams(pi, A, c, mu, Sigma), reseed


def temporal_model(
    data: Pooled,
    p: SpatialParams,
    dt: float,
    log_extra=None,
    *,
    spatial: bool = True,
    blend: str = "smooth",
) -> HMM:
    """Viterbi alignment -> tmu, ttS, tsS; joint PD covariance; the HMM.

    ``log_extra`` (L, N): a fixed alignment factor (refinement only): added to the spatial
    emissions, or, with ``spatial=False``, the whole alignment emission (time alone).
    """
    logB, logNc, post = e_step(data.X, data.lengths, p, log_extra)
    logE = logB if log_extra is None else (logB + log_extra if spatial else log_extra)
    if not spatial:
        post = forward_backward(logE, data.lengths, p.pi, p.A, end_state=True)
    path, _ = viterbi_paths(logE, data.lengths, p.pi, p.A, end_state=True)
    L = len(path)
    w_t = np.repeat(data.seq_w, data.lengths)
    resp = np.exp(logNc - logB[:, :, None])  # (L, N, M) component given state
    N, M, _ = p.mu.shape
    owner = np.zeros((L, N, M))
    owner[np.arange(L), path] = resp[np.arange(L), path]
    owner *= w_t[:, None, None]
    soft = post.gamma[:, :, None] * resp * w_t[:, None, None]
    tmu, ttS, tsS = temporal_stats(data.t, data.X, owner, soft, dt)
    Sigma = joint_covariance(ttS, tsS, p.Sigma)
    means = np.concatenate([tmu[..., None], p.mu], axis=2)
    phase_mu, phase_S = phase_gaussians(path, data.lengths, data.X, owner, p.Sigma, means, Sigma)
    return HMM(p.pi, p.A, p.c, means, Sigma, dt, phase_mu, phase_S, blend)


def run_extents(path: np.ndarray, data: Pooled, N: int) -> tuple[np.ndarray, np.ndarray]:
    """(N,) start and end [s] of each state's run on the Viterbi paths, averaged over the
    sequences with their weights (a left-to-right path visits every state once, in order, so
    consecutive states' extents meet)."""
    lo, hi = np.zeros(N), np.zeros(N)
    start = 0
    for n_e, w in zip(data.lengths, data.seq_w, strict=True):
        t = data.t[start : start + n_e]
        q = path[start : start + n_e]
        dt_e = t[1] - t[0] if n_e > 1 else 0.0
        first = np.searchsorted(q, np.arange(N), side="left")  # q is nondecreasing
        last = np.searchsorted(q, np.arange(N), side="right")
        lo += w * np.where(first < n_e, t[np.minimum(first, n_e - 1)] - 0.5 * dt_e, t[-1])
        hi += w * np.where(last > 0, t[np.maximum(last - 1, 0)] + 0.5 * dt_e, t[0])
        start += n_e
    W = data.seq_w.sum()
    return lo / W, np.maximum(hi / W, lo / W + 1e-9)


def joint_model(data: Pooled, p: SpatialParams, dt: float, blend: str = "smooth") -> HMM:
    """The HMM of an EM run on ``[t, s]`` (time as the first column of ``data.X``).

    EM finds the segmentation. Each state then spans, on the common axis, the mean of its
    Viterbi runs' extents over the demos (so neighbours meet), and the states' regression lines
    are the weighted least-squares fit of every demo's samples through the smooth blend
    (``kinteach.hmm.lines.blended_lines``), with each state's residual covariance and a ridge:
    the same instants of every demo count for a state, so a demo that is offset in space and
    segmented a little earlier does not tilt its line, and a state whose timing differs between
    demos (a pause, which no alignment can pin) does not get a temporal Gaussian as wide as that
    spread (``docs/reproduction.md``). The phase Gaussians come from the same
    paths. M > 1: the components' owned-sample Gaussians, unchanged.
    """
    logB, logNc, post = e_step(data.X, data.lengths, p)
    path, _ = viterbi_paths(logB, data.lengths, p.pi, p.A, end_state=True)
    L = len(path)
    N, M, d = p.mu.shape
    w_t = np.repeat(data.seq_w, data.lengths)
    resp = np.exp(logNc - logB[:, :, None])  # (L, N, M)
    owner = np.zeros((L, N, M))
    owner[np.arange(L), path] = resp[np.arange(L), path]
    owner *= w_t[:, None, None]
    n = owner.sum(axis=0)  # (N, M)
    soft = post.gamma[:, :, None] * resp * w_t[:, None, None]
    use = np.where((n > EMPTY_WEIGHT)[None], owner, soft)
    n = np.maximum(use.sum(axis=0), 1e-300)
    mu = np.einsum("lnm,ld->nmd", use, data.X) / n[..., None]  # (N, M, 1+D)
    dZ = data.X[:, None, None, :] - mu[None]  # (L, N, M, 1+D)
    Sigma = np.einsum("lnm,lnmd,lnme->nmde", use, dZ, dZ) / n[..., None, None]
    r = ridge(data.X[:, 1:], w_t)
    Sigma[..., 0, 0] += dt**2 / 12.0
    Sigma[..., 1:, 1:] += np.diag(r)
    if M == 1:
        lo, hi = run_extents(path, data, N)
        lo, hi = fitted_borders(data.X[:, 0], data.X[:, 1:], w_t, lo, hi)
        tmu, ttS = 0.5 * (lo + hi), (hi - lo) ** 2 / 12.0  # (N,) each state's own span
        t = data.X[:, 0]
        zeta = smooth_weights(t, *segment_bounds(tmu, ttS))  # (L, N)
        y, beta, C = blended_lines(t, data.X[:, 1:], w_t, zeta, tmu, r)
        for i in range(N):
            mu[i, 0], Sigma[i, 0] = line_gaussian(tmu[i], ttS[i], y[i], beta[i], C[i])
    Sigma = 0.5 * (Sigma + np.swapaxes(Sigma, -1, -2))
    phase_mu, phase_S = phase_gaussians(
        path, data.lengths, data.X[:, 1:], owner, Sigma[..., 1:, 1:], mu, Sigma
    )
    return HMM(p.pi, p.A, p.c, mu, Sigma, dt, phase_mu, phase_S, blend)


def learn(
    sequences: Sequence[tuple[np.ndarray, np.ndarray]],
    n_states: int,
    n_gaussians: int = 1,
    *,
    weights=None,
    max_iter: int = 100,
    tol: float = 1e-6,
    rng: np.random.Generator | None = None,
    blend: str = "smooth",
    joint_time: bool = False,
) -> tuple[HMM, FitReport]:
    """Learn a left-to-right HMM primitive from demonstrations.

    Args:
        sequences: ``[(t (T,), X (T, D)), ...]``: times in seconds (each shifted to start at
            0) and the D spatial dims in their own units.
        n_states: N >= 1. n_gaussians: M >= 1 Gaussians per state.
        weights: (E,) sequence weights (default all 1).
        max_iter: EM iterations at most. tol: relative log-likelihood tolerance.
        rng: seeds the k-means start of the components when M > 1 (None: time order).
        blend: how the model's generation weighs its states (``kinteach.hmm.blend``).
        joint_time: EM on ``[t, s]`` jointly (for demos on one aligned time axis, where time
            is a reliable cue) instead of the papers' EM on s followed by Viterbi temporal
            statistics (step 3 of the module docstring).
    Returns:
        The model (dt = the median sample period) and the FitReport.
    Raises:
        HMMInputError (a ValueError): bad shapes, NaN, non-increasing t, too few samples.
    """
    if int(n_states) < 1 or int(n_gaussians) < 1:
        raise HMMInputError(f"n_states and n_gaussians must be >= 1, got {n_states}, {n_gaussians}")
    if max_iter < 0 or not tol >= 0:
        raise HMMInputError(f"max_iter must be >= 0 and tol >= 0, got {max_iter}, {tol}")
    data = pool(sequences, weights)
    if joint_time:
        data = Pooled(data.t, np.column_stack([data.t, data.X]), data.lengths, data.seq_w, data.dt)
    N, M = int(n_states), int(n_gaussians)
    r = ridge(data.X, np.repeat(data.seq_w, data.lengths))
    start, reseed = initial_params(data, N, M, r, rng)
    p, log = baum_welch(
        data.X, data.lengths, data.seq_w, start, r, max_iter=max_iter, tol=tol, reseed=reseed
    )
    if joint_time:
        model = joint_model(data, p, data.dt, blend)
    else:
        model = temporal_model(data, p, data.dt, blend=blend)
    report = FitReport(
        log.log_likelihoods,
        log.iterations,
        log.converged,
        log.fell,
        log.fall_iteration,
        log.reseeded,
        log.objectives,
    )
    return model, report
