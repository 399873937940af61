"""Refinement on the primitive's clock: the states as time segments, refit where corrected.

kinteach's default reading of [Lee2011] IV-C for demos that live on the primitive's time axis
(a run log of the primitive, or a demo aligned to it, ``kinteach.hmm.align``). Both sequences
of IV-C, the new demo with weight ``eta`` and the motion generated from the current model with
weight ``1 - eta``, are on one clock, so the instants a state explains are known from the
current model itself: its segment ``[b_i, b_{i+1})`` of the smooth blend
(``kinteach.hmm.blend.segment_bounds``). IV-C's M-step is then, for the spatial part, the
weighted least-squares line of the samples of both sequences in the segment (the regression of
eq. 2, with the residual covariance of eq. 3 and a ridge); the state keeps its temporal
Gaussian, because both sequences are on the primitive's own clock. The phase Gaussians
(``kinteach.hmm.phase``) carry the same line over the state's phase.

The generated motion stands for the old model's distribution, not for one trajectory: its
samples carry the old state's conditional covariance ``ssS - stS ttS^-1 tsS`` into the fit
(weighted like them), so a refit segment's tube is ``(1 - eta)`` times the old spread plus the
spread between old and new motion (a plain M-step on the generated mean would shrink it to the
ridge).

A correction window ``[t0, t1]`` (the teacher's touch) selects the segments it overlaps; the states
that act before ``t0`` keep their parameters bitwise, and so do those that start after ``t1``. The
last state k that acts before the touch (whose incoming transition starts before ``t0``) is split:
it stays as it was (bitwise, so the blend before the touch is unchanged), and a new state k' is
inserted after it whose transition from k starts exactly at the touch ``t_e = t0`` and whose end is
k's (if the touch falls inside k's own incoming transition, the two overlap and the cap below keeps
the weights a partition of unity). The smooth blend's weights have compact support and the weight of
"k' or later" is capped by k''s own (``kinteach.hmm.blend.smooth_weights``), so nothing after k acts
before ``t_e``: the motion before the touch is the old motion, to round-off. k' regresses on the
samples from ``t_e`` to k's border with the line through the old motion at ``t_e`` (no offset to
blend in), and the correction grows over k's transition into k'. With k's own segment cut short, its
expected stay (its A row) is that of the part before the transition's middle. A segment that ends
less than ``MIN_SPLIT_S`` after ``t_e`` is kept, and the correction starts with the next one.

``keep`` (a refinement of some dims only): the kept dims keep their old line and conditional
covariance bitwise in every refit state (their cross terms with the refit dims halved until PD),
so their motion and tube stay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.hmm.blend import TRANSITION, segment_bounds
from kinteach.hmm.lines import anchored_fit, keep_block, line_fit, line_gaussian
from kinteach.hmm.model import HMM
from kinteach.hmm.phase import derived_phase

#: A segment is split at the touch only if it lasts at least this long after it [s].
MIN_SPLIT_S = 0.15


@dataclass(frozen=True, slots=True)
class Refit:
    """A refinement's result: the model, the indices (in it) of the refit states, and of the two
    states a split made of one (empty without a split)."""

    model: HMM
    refit: tuple[int, ...]
    split: tuple[int, ...]


def split_border(t_e: float, hi: float, L_k: float) -> float:
    """The border c between the kept state k (length L_k, end hi) and the inserted state k'
    (end hi) whose transition ``[c - r, c + r]`` starts at t_e, with
    ``r = TRANSITION min(L_k, L_k')`` and ``L_k' = 2 (hi - c)``."""
    c = (t_e + 2.0 * TRANSITION * hi) / (1.0 + 2.0 * TRANSITION)  # when L_k' <= L_k
    if 2.0 * (hi - c) > L_k:
        c = t_e + TRANSITION * L_k
    return c


def refit_segments(
    model: HMM,
    t: np.ndarray,
    X: np.ndarray,
    gen_t: np.ndarray,
    gen_X: np.ndarray,
    eta: float,
    window: tuple[float, float] | None,
    ridge: np.ndarray,
    keep: np.ndarray | None = None,
    split: bool = True,
) -> Refit:
    """Refit the segments a demo corrects (module docstring).

    Args:
        model: the current primitive (M = 1).
        t, X: (T,), (T, D) the new demo on the primitive's clock [s].
        gen_t, gen_X: the motion the model generates on its dt.
        eta: weight of the new demo. window: (t0, t1) [s] or None (every state).
        ridge: (D,) spatial ridge in the data's units squared.
        keep: (D,) bool, dims whose motion stays (None: none).
        split: split the state that holds the touch (False keeps it: the correction then
            starts with the next state, the rule this one replaces; for comparison).
    """
    dt = model.dt
    mu, Sigma = model.state_gaussians()  # (N, 1+D), (N, 1+D, 1+D)
    bounds, r = segment_bounds(mu[:, 0], Sigma[:, 0, 0])  # (N + 1,), (N - 1,)
    half = np.sqrt(3.0 * Sigma[:, 0, 0])  # (N,)
    if model.phase_means is not None and model.phase_covariances is not None:
        pmu, pS = model.phase_means[:, 0], model.phase_covariances[:, 0]
    else:
        pmu, pS = derived_phase(mu, Sigma)
    N, D = model.n_states, model.n_dims
    states: list[tuple] = []  # (kind, source state, ...)
    if window is None:
        states = [("fit", i, bounds[i], bounds[i + 1]) for i in range(N)]
    else:
        t0, t1 = window
        # s_i: where state i starts to act (its incoming transition); k: the last before t0
        s_in = np.r_[-np.inf, bounds[1:-1] - r]  # (N,)
        k = int(np.flatnonzero(s_in < t0)[-1])
        for i in range(N):
            if i < k or bounds[i] > t1:
                states.append(("keep", i))
            elif i > k:
                states.append(("fit", i, bounds[i], bounds[i + 1]))
            else:
                t_e = t0
                end = mu[i, 0] + half[i]
                if not split or min(end, bounds[i + 1]) - t_e < MIN_SPLIT_S:
                    states.append(("keep", i))
                    continue
                c = split_border(t_e, end, 2.0 * half[i])
                states.append(("cut", i, c))
                states.append(("anchored", i, t_e, bounds[i + 1], c))
    n_new = len(states)
    means = np.empty((n_new, 1 + D))
    covs = np.empty((n_new, 1 + D, 1 + D))
    pmeans, pcovs = np.empty_like(means), np.empty_like(covs)
    stay = np.empty(n_new)
    refit, pair = [], []
    for k, (kind, i, *rest) in enumerate(states):
        means[k], covs[k], pmeans[k], pcovs[k] = mu[i], Sigma[i], pmu[i], pS[i]
        stay[k] = model.transition[i, i]
        if kind == "keep":
            continue
        if kind == "cut":  # the state before the touch: bitwise, its stay shortened
            L = max(rest[0] - bounds[i], dt)
            stay[k] = 1.0 - min(dt / L, 1.0)
            pair.append(k)
            continue
        lo, hi = rest[0], rest[1]
        sel_g = (gen_t >= lo) & (gen_t < hi)
        sel_d = (t >= lo) & (t < hi)
        x = np.r_[t[sel_d], gen_t[sel_g]]
        S = np.vstack([X[sel_d], gen_X[sel_g]])
        w = np.r_[np.full(sel_d.sum(), eta), np.full(sel_g.sum(), 1.0 - eta)]
        if w.sum() <= 0 or len(x) < 2:
            continue
        # the old distribution's spread, carried by the generated motion (module docstring)
        w_gen = (1.0 - eta) * sel_g.sum() / w.sum()
        slope_old = Sigma[i, 1:, 0] / Sigma[i, 0, 0]  # (D,)
        C_old = Sigma[i, 1:, 1:] - np.outer(slope_old, Sigma[i, 0, 1:])  # (D, D), eq. 3
        if kind == "anchored":  # k': from the touch, through the old motion there
            c = rest[2]
            L = 2.0 * (mu[i, 0] + half[i] - c)  # k' spans [c - L/2, k's end]
            tmu, ttS = c, L**2 / 12.0
            y0 = np.array([np.interp(lo, gen_t, g) for g in gen_X.T])
            beta, C_res = anchored_fit(x, S, w, lo, y0, ridge)
            y_mid = y0 + beta * (c - lo)
            pair.append(k)
        else:  # the state keeps its timing (the clock is the primitive's), refits its line
            tmu, ttS = mu[i, 0], Sigma[i, 0, 0]
            L = 2.0 * half[i]
            beta, y_mid, C_res = line_fit(x, S, w, tmu, ridge)
        C_new = C_res + w_gen * C_old
        if keep is not None and keep.any():  # kept dims: the old line and spread, bitwise
            y_old = mu[i, 1:] + slope_old * (tmu - mu[i, 0])
            beta[keep], y_mid[keep] = slope_old[keep], y_old[keep]
            C_new = keep_block(C_new, C_old, keep)
        means[k], covs[k] = line_gaussian(tmu, ttS, y_mid, beta, C_new)
        pmeans[k], pcovs[k] = line_gaussian(0.5, 1.0 / 12.0, y_mid, beta * L, C_new)
        stay[k] = 1.0 - min(dt / max(L, dt), 1.0)
        refit.append(k)
    stay[-1] = 1.0
    A = np.diag(stay) + np.diag(1.0 - stay[:-1], 1)
    pi = np.zeros(n_new)
    pi[0] = 1.0
    new = HMM(
        pi,
        A,
        np.ones((n_new, 1)),
        means[:, None],
        covs[:, None],
        dt,
        pmeans[:, None],
        pcovs[:, None],
        model.blend,
    )
    return Refit(new, tuple(refit), tuple(pair))
