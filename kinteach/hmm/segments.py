"""Refinement on the primitive's clock: the states as time segments, refit where corrected.

kinteach's default reading of [Lee2011] IV-C for demos that live on the primitive's time axis
(a run log of the primitive, or a demo aligned to it, ``kinteach.hmm.align``). Both sequences
of IV-C, the new demo with weight ``eta`` and the motion generated from the current model with
weight ``1 - eta``, are on one clock, so the state that explains an instant is known from the
current model itself: state i owns the segment ``[b_i, b_{i+1})`` of the generated motion where
its responsibility is the largest. IV-C's M-step is then the weighted Gaussian of the samples of
both sequences in the segment, over ``[t, s]`` (mean, covariance with a ridge, ``dt^2 / 12``
added to the temporal variance), and over ``[tau, s]`` for the per-state phase
(``kinteach.hmm.phase``).

A correction window ``[t0, t1]`` (the teacher's touch) selects the segments it overlaps. The
segment that holds ``t0`` is split there when both parts are at least ``MIN_SPLIT_S`` long:
its part before ``t0`` is refit on the generated motion alone (the motion it already had), its
part from ``t0`` on is refit like every corrected segment. So the refined motion changes from
the touch on, not from the next state boundary, and the motion before the touch stays as it was
(it changes only in the smooth blend's tail just before ``t0``, by the next segment's offset
there, which is small where the teacher's correction starts gently). A split adds one state,
with ``a_ii = 1 - dt / L`` for a segment of L seconds. Segments after ``t1`` and before ``t0``
keep their parameters bitwise.

The generated motion stands for the old model's distribution, not for one trajectory: its
samples carry the old state's conditional covariance ``ssS - stS ttS^-1 tsS`` into the fit
(weighted like them), so a refit segment's tube is ``(1 - eta)`` the old spread plus the
spread between old and new motion, and ``eta = 0`` would keep it (a plain M-step on the
generated mean would shrink it to the ridge).

``dims`` (a refinement of some dims only): the other dims of the demo are replaced by the
generated motion before the fit, and carry the old conditional covariance with the demo's
weight too, so their motion and their tube stay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.hmm.model import HMM

#: The corrected part of a split segment lasts at least this [s]; a segment that ends sooner
#: after the touch is kept, and the correction starts with the next one.
MIN_SPLIT_S = 0.15
#: The split's border lies this far after the touch, so the smooth blend's tail of the
#: corrected state barely reaches before the touch.
SPLIT_LEAD_S = 0.2


@dataclass(frozen=True, slots=True)
class Segments:
    """The states' time segments on the generated grid: ``bounds`` (N + 1,) in seconds."""

    bounds: np.ndarray


def state_segments(zeta: np.ndarray, t: np.ndarray) -> Segments:
    """Segments from generated responsibilities zeta (T, N) on the grid t (T,) [s]: state i
    owns the samples where it is the most responsible (made monotone: left-to-right)."""
    N = zeta.shape[1]
    owner = np.maximum.accumulate(np.argmax(zeta, axis=1))  # (T,), nondecreasing
    bounds = np.empty(N + 1)
    bounds[0], bounds[N] = t[0], t[-1] + (t[1] - t[0])
    for i in range(1, N):
        k = np.searchsorted(owner, i, side="left")  # first sample owned by state >= i
        bounds[i] = t[min(k, len(t) - 1)] if k < len(t) else bounds[N]
    return Segments(np.maximum.accumulate(bounds))


def weighted_gaussian(
    x: np.ndarray, S: np.ndarray, w: np.ndarray, ridge: np.ndarray, dx: float
) -> tuple[np.ndarray, np.ndarray]:
    """Mean (1+D,) and covariance (1+D, 1+D) of the weighted samples ``[x, S]``.

    Args:
        x: (n,) the time variable (seconds or phase). S: (n, D) spatial samples.
        w: (n,) sample weights. ridge: (D,) added to the spatial diagonal.
        dx: the time variable's sample step (``dx^2 / 12`` is added to its variance).
    """
    Z = np.column_stack([x, S])  # (n, 1+D)
    W = w.sum()
    mu = w @ Z / W
    dZ = Z - mu
    C = (dZ * w[:, None]).T @ dZ / W
    C[0, 0] += dx**2 / 12.0
    C[1:, 1:] += np.diag(ridge)
    return mu, 0.5 * (C + C.T)


def line_gaussian(
    a: float, b: float, y_mid: np.ndarray, beta: np.ndarray, C_res: np.ndarray, dx: float
) -> tuple[np.ndarray, np.ndarray]:
    """The Gaussian over ``[t, s]`` of a state spanning ``[a, b)`` whose regression (eq. 2) is
    the line through ``y_mid`` at the segment's middle with slope ``beta`` (D,) and whose
    conditional covariance (eq. 3) is ``C_res`` (D, D): ``tmu`` and ``ttS`` of the uniform
    segment, ``tsS = beta ttS``, ``ssS = C_res + beta beta^T ttS``."""
    tmu = 0.5 * (a + b)
    ttS = (b - a) ** 2 / 12.0 + dx**2 / 12.0
    D = len(y_mid)
    C = np.empty((1 + D, 1 + D))
    C[0, 0] = ttS
    C[0, 1:] = C[1:, 0] = beta * ttS
    C[1:, 1:] = C_res + np.outer(beta, beta) * ttS
    return np.r_[tmu, y_mid], C


def anchored_fit(
    x: np.ndarray, S: np.ndarray, w: np.ndarray, x0: float, y0: np.ndarray, ridge: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Slope beta (D,) of the weighted least-squares line through ``(x0, y0)``,
    ``s = y0 + beta (t - x0)``, and its weighted residual covariance (D, D) plus the ridge."""
    d = x - x0  # (n,)
    beta = (w * d) @ (S - y0) / max(float(w @ d**2), 1e-300)  # (D,)
    R = S - y0 - np.outer(d, beta)  # (n, D)
    return beta, (R * w[:, None]).T @ R / w.sum() + np.diag(ridge)


def refit_segments(
    model: HMM,
    t: np.ndarray,
    X: np.ndarray,
    gen_t: np.ndarray,
    gen_X: np.ndarray,
    zeta: np.ndarray,
    eta: float,
    window: tuple[float, float] | None,
    ridge: np.ndarray,
    keep: np.ndarray | None = None,
) -> tuple[HMM, tuple[int, ...], tuple[int, ...]]:
    """The refined model, the indices (in the new model) of the states refit, and of the states
    that come from a split.

    Args:
        model: the current primitive (M = 1).
        t, X: (T,), (T, D) the new demo on the primitive's clock [s].
        gen_t, gen_X, zeta: the motion the model generates on its dt, and its responsibilities.
        eta: weight of the new demo. window: (t0, t1) [s] or None (every state).
        ridge: (D,) spatial ridge in the data's units squared.
        keep: (D,) bool, dims whose motion stays (None: none).
    """
    dt = model.dt
    bounds = state_segments(zeta, gen_t).bounds  # (N + 1,)
    N = model.n_states
    if keep is not None and keep.any():
        X = np.array(X)
        X[:, keep] = np.column_stack([np.interp(t, gen_t, gen_X[:, d]) for d in np.flatnonzero(keep)])
    # each new segment: (start, stop, source state, refit?, split?)
    plan: list[tuple[float, float, int, bool, bool]] = []
    t0, t1 = (-np.inf, np.inf) if window is None else window
    for i in range(N):
        a, b = bounds[i], bounds[i + 1]
        if b <= t0 or a > t1:
            plan.append((a, b, i, False, False))
        elif a < t0 and b - t0 >= MIN_SPLIT_S + SPLIT_LEAD_S:
            t_s = t0 + SPLIT_LEAD_S
            plan.append((a, t_s, i, False, True))
            plan.append((t_s, b, i, True, True))
        elif a < t0:  # ends within MIN_SPLIT_S + SPLIT_LEAD_S of the touch: kept
            plan.append((a, b, i, False, False))
        else:
            plan.append((a, b, i, True, False))
    mu, Sigma = model.state_gaussians()
    if model.phase_means is not None:
        pmu, pS = model.phase_means[:, 0], model.phase_covariances[:, 0]
    else:
        from kinteach.hmm.phase import derived_phase

        pmu, pS = derived_phase(mu, Sigma)
    n_new = len(plan)
    means = np.empty((n_new, 1 + model.n_dims))
    covs = np.empty((n_new, 1 + model.n_dims, 1 + model.n_dims))
    pmeans, pcovs = np.empty_like(means), np.empty_like(covs)
    stay = np.empty(n_new)
    refit, split = [], []
    for k, (a, b, i, fit, is_split) in enumerate(plan):
        if not fit and not is_split:  # untouched: bitwise the old state
            means[k], covs[k], pmeans[k], pcovs[k] = mu[i], Sigma[i], pmu[i], pS[i]
            stay[k] = model.transition[i, i]
            continue
        L = max(b - a, dt)
        stay[k] = 1.0 - min(dt / L, 1.0) if k < n_new - 1 else 1.0
        # the old state's line and conditional covariance (eq. 2, 3)
        slope_old = Sigma[i, 1:, 0] / Sigma[i, 0, 0]  # (D,)
        C_old = Sigma[i, 1:, 1:] - np.outer(slope_old, Sigma[i, 0, 1:])
        if not fit:  # the part of a split state before the touch: the old line on [a, b)
            y_mid = mu[i, 1:] + slope_old * (0.5 * (a + b) - mu[i, 0])
            means[k], covs[k] = line_gaussian(a, b, y_mid, slope_old, C_old, dt)
            pmeans[k], pcovs[k] = line_gaussian(0.0, 1.0, y_mid, slope_old * L, C_old, dt / L)
            split.append(k)
            continue
        lo = max(a, t0)  # a state holding the touch is fit from the touch on
        sel_g = (gen_t >= lo) & (gen_t < b)
        sel_d = (t >= lo) & (t < b)
        w_demo = eta if fit else 0.0
        x = np.r_[t[sel_d], gen_t[sel_g]]
        S = np.vstack([X[sel_d], gen_X[sel_g]])
        w = np.r_[np.full(sel_d.sum(), w_demo), np.full(sel_g.sum(), 1.0 - w_demo if fit else 1.0)]
        if w.sum() <= 0 or len(x) < 2:
            means[k], covs[k], pmeans[k], pcovs[k] = mu[i], Sigma[i], pmu[i], pS[i]
            stay[k] = model.transition[i, i]
            continue
        # the generated motion stands for the old model's distribution: its samples carry the
        # old state's conditional covariance (else the tube would shrink to the ridge)
        w_gen = w[sel_d.sum() :].sum() / w.sum()
        C = Sigma[i, 1:, 1:] - np.outer(Sigma[i, 1:, 0], Sigma[i, 0, 1:]) / Sigma[i, 0, 0]
        extra = w_gen * C
        if keep is not None and keep.any():
            kk = np.ix_(keep, keep)
            extra[kk] += (1.0 - w_gen) * C[kk]  # kept dims: the demo's part is the old motion
        if a < t0:  # the line through the old motion at the touch, so nothing steps there
            y0 = np.array([np.interp(t0, gen_t, g) for g in gen_X.T])
            beta, C_res = anchored_fit(x, S, w, t0, y0, ridge)
            y_mid = y0 + beta * (0.5 * (a + b) - t0)
            means[k], covs[k] = line_gaussian(a, b, y_mid, beta, C_res + extra, dt)
            pmeans[k], pcovs[k] = line_gaussian(0.0, 1.0, y_mid, beta * L, C_res + extra, dt / L)
        else:
            means[k], covs[k] = weighted_gaussian(x, S, w, ridge, dt)
            covs[k, 1:, 1:] += extra
            pmeans[k], pcovs[k] = weighted_gaussian((x - a) / L, S, w, ridge, dt / L)
            pcovs[k, 1:, 1:] += extra
        refit.append(k)
        if is_split:
            split.append(k)
    A = np.diag(stay) + np.diag(1.0 - stay[:-1], 1)
    A[-1, -1] = 1.0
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
    return new, tuple(refit), tuple(split)
