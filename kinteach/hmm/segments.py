"""Refinement on the primitive's clock: the states as time segments, refit where corrected.

kinteach's default reading of [Lee2011] IV-C for demos that live on the primitive's time axis
(a run log of the primitive, or a demo aligned to it, ``kinteach.hmm.align``). Both sequences
of IV-C, the new demo with weight ``eta`` and the motion generated from the current model with
weight ``1 - eta``, are on one clock, so the instants a state explains are known from the
current model itself: its segment ``[b_i, b_{i+1})`` of the smooth blend
(``kinteach.hmm.blend.segment_bounds``). IV-C's M-step is then, for the spatial part, the
weighted least-squares fit of the refit states' lines (the regressions of eq. 2) to the samples
of both sequences in their segments, through the refined model's blend with the other states'
lines held, as learning fits them (``kinteach.hmm.lines.blended_lines``), with the residual
covariance of eq. 3 and a ridge; a state keeps its temporal Gaussian, because both sequences are
on the primitive's own clock. The phase Gaussians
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
inserted after it whose transition from k starts exactly at the touch ``t_e = t0`` and lasts
``ONSET_S`` (less where k ends sooner), and whose end is k's (if the touch falls inside k's own
incoming transition, the two overlap and the cap below keeps the weights a partition of unity, so
the correction then grows as k's incoming transition completes). The refined model stores its
transitions' half-widths (``HMM.transition_widths``): every other border keeps its place and its
width, and the inserted one is short whatever the states' lengths (the rule from the lengths
would make it as long as the rest of k). The smooth blend's weights have compact support and the
weight of "k' or later" is capped by k's own (``kinteach.hmm.blend.smooth_weights``), so nothing
after k acts before ``t_e``: the motion before the touch is the old motion, to round-off. k''s
line is fit with the others (it has no weight at ``t_e``, so no offset to blend in). With k's own
segment cut short, its expected stay (its A row) is
that of the part before the transition's middle. A segment that ends less than ``MIN_SPLIT_S``
after ``t_e`` is kept, and the correction starts with the next one.

``keep`` (a refinement of some dims only): the kept dims keep their old line and conditional
covariance bitwise in every refit state (their cross terms with the refit dims halved until PD),
so their motion and tube stay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.hmm.blend import segment_bounds, smooth_weights
from kinteach.hmm.lines import blended_lines, keep_block, line_gaussian
from kinteach.hmm.model import HMM
from kinteach.hmm.phase import derived_phase

#: A segment is split at the touch only if it lasts at least this long after it [s].
MIN_SPLIT_S = 0.15

#: The length of the transition from the state that holds the touch into the inserted one [s]:
#: the correction's onset. Half a second, about as long as a teacher's push takes to build up,
#: so the correction neither waits for the next state nor steps in.
ONSET_S = 0.5


@dataclass(frozen=True, slots=True)
class Refit:
    """A refinement's result: the model, the indices (in it) of the refit states, and of the two
    states a split made of one (empty without a split)."""

    model: HMM
    refit: tuple[int, ...]
    split: tuple[int, ...]


def split_onset(t_e: float, end: float) -> float:
    """The half-width r of the transition from the kept state k into the inserted state k',
    which starts at the touch t_e and ends no later than k's own end: ``ONSET_S / 2``, or less
    where k ends sooner; the border is ``t_e + r``."""
    return min(0.5 * ONSET_S, 0.5 * (end - t_e))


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
    bounds, r = segment_bounds(mu[:, 0], Sigma[:, 0, 0], model.transition_widths)
    half = np.sqrt(3.0 * Sigma[:, 0, 0])  # (N,)
    if model.phase_means is not None:
        pmu, pS = model.phase_means[:, 0], model.phase_covariances[:, 0]
    else:
        pmu, pS = derived_phase(mu, Sigma)
    N = model.n_states
    states: list[tuple] = []  # (kind, source state, ...)
    widths_at: tuple[int, float] | None = None  # where a split inserts a border, and its r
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
                r_split = split_onset(t_e, min(end, bounds[i + 1]))
                states.append(("cut", i, t_e + r_split))
                states.append(("anchored", i, t_e, bounds[i + 1], t_e + r_split))
                widths_at = (i, r_split)  # the inserted border: after r[:i]
    if widths_at is not None:  # every other border keeps its place and its width
        r = np.insert(r, widths_at[0], widths_at[1])
    n_new = len(states)
    means = np.array([mu[i] for _, i, *_ in states])  # (n_new, 1+D)
    covs = np.array([Sigma[i] for _, i, *_ in states])
    pmeans = np.array([pmu[i] for _, i, *_ in states])
    pcovs = np.array([pS[i] for _, i, *_ in states])
    stay = np.array([model.transition[i, i] for _, i, *_ in states])
    tmu, L = means[:, 0].copy(), 2.0 * half[[i for _, i, *_ in states]]  # (n_new,)
    pair: list[int] = []
    for k, (kind, i, *rest) in enumerate(states):
        if kind == "cut":  # the state before the touch: bitwise, its stay shortened
            stay[k] = 1.0 - min(dt / max(rest[0] - bounds[i], dt), 1.0)
            pair.append(k)
        elif kind == "anchored":  # k' spans [c - L/2, k's end], its border with k at c
            tmu[k] = rest[2]
            L[k] = 2.0 * (mu[i, 0] + half[i] - rest[2])
            pair.append(k)
    refit = [k for k, (kind, *_) in enumerate(states) if kind in ("fit", "anchored")]
    if refit:
        lines = refit_lines(states, refit, tmu, L, r, means, covs, (t, X, gen_t, gen_X, eta), ridge)
        for k, (y_mid, beta, C_new) in zip(refit, lines, strict=True):
            i = states[k][1]
            if keep is not None and keep.any():  # kept dims: the old line and spread, bitwise
                slope_old = Sigma[i, 1:, 0] / Sigma[i, 0, 0]
                C_old = Sigma[i, 1:, 1:] - np.outer(slope_old, Sigma[i, 0, 1:])
                beta[keep] = slope_old[keep]
                y_mid[keep] = (mu[i, 1:] + slope_old * (tmu[k] - mu[i, 0]))[keep]
                C_new = keep_block(C_new, C_old, keep)
            means[k], covs[k] = line_gaussian(tmu[k], L[k] ** 2 / 12.0, y_mid, beta, C_new)
            pmeans[k], pcovs[k] = line_gaussian(0.5, 1.0 / 12.0, y_mid, beta * L[k], C_new)
            stay[k] = 1.0 - min(dt / max(L[k], dt), 1.0)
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
        r,
    )
    return Refit(new, tuple(refit), tuple(pair))


def refit_lines(states, refit, tmu, L, r, means, covs, data, ridge) -> list[tuple]:
    """The refit states' lines, fit through the new model's blend (as learning fits them,
    ``kinteach.hmm.lines.blended_lines``) with every other state's line held: weighted least
    squares of the new demo (weight eta) and the generated motion (1 - eta) over the refit
    states' segments.

    Args:
        states: the new model's states (``refit_segments``). refit: indices of the refit ones.
        tmu, L: (n_new,) each new state's temporal mean and length [s]. r: (n_new - 1,) the
            transitions' half-widths [s]. means, covs: (n_new, 1+D), (n_new, 1+D, 1+D) the
            source states' Gaussians (for the held lines and the old spread).
        data: (t, X, gen_t, gen_X, eta). ridge: (D,).
    Returns:
        Per refit state ``(y_mid (D,), beta (D,), C (D, D))``: the line through y_mid at its
        tmu and its covariance, the residuals' plus the old spread carried by the generated
        samples (module docstring).
    """
    t, X, gen_t, gen_X, eta = data
    bounds = segment_bounds(tmu, L**2 / 12.0, r)[0]
    lo = min(states[k][2] for k in refit)
    hi = max(states[k][3] for k in refit)
    if refit[0] == 0:  # the first and last states act before and after their segments
        lo = -np.inf
    if refit[-1] == len(states) - 1:
        hi = np.inf
    sel_d, sel_g = (t >= lo) & (t < hi), (gen_t >= lo) & (gen_t < hi)
    x = np.r_[t[sel_d], gen_t[sel_g]]
    S = np.vstack([X[sel_d], gen_X[sel_g]])
    w = np.r_[np.full(sel_d.sum(), eta), np.full(sel_g.sum(), 1.0 - eta)]
    from_gen = np.r_[np.zeros(sel_d.sum()), np.ones(sel_g.sum())]
    zeta = smooth_weights(x, bounds, r)  # (n, n_new)
    slope = covs[:, 1:, 0] / covs[:, :1, 0]  # (n_new, D): each source state's old line
    held = [k for k in range(len(states)) if k not in refit]
    fixed = np.zeros_like(S)
    for k in held:
        fixed += zeta[:, k : k + 1] * (means[k, 1:] + slope[k] * (x[:, None] - means[k, 0]))
    y, beta, C = blended_lines(x, S - fixed, w, zeta[:, refit], tmu[refit], ridge)
    wz = w[:, None] * zeta[:, refit]  # (n, R)
    w_gen = (wz * from_gen[:, None]).sum(axis=0) / np.maximum(wz.sum(axis=0), 1e-300)
    out = []
    for j, k in enumerate(refit):
        C_old = covs[k, 1:, 1:] - np.outer(slope[k], covs[k, 0, 1:])  # (D, D), eq. 3
        out.append((y[j], beta[j], C[j] + w_gen[j] * C_old))
    return out
