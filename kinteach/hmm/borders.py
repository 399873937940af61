"""Where the states of an aligned primitive meet: the borders the blend of lines fits best.

On an aligned axis EM finds the segmentation (each state's extent the mean of its Viterbi runs,
``kinteach.hmm.learn.run_extents``), and the states' lines are then fitted through the smooth
blend (``kinteach.hmm.lines.blended_lines``). EM places a border where the joint Gaussians over
``[t, s]`` trade off best, which is not where a blend of straight lines follows a curved motion
best: with few states the generated mean cuts the demonstrations' corners. This step moves the
inner borders (the first start and the last end stay) to minimise the residual of the lines'
weighted least-squares fit through the blend, the quantity the generated mean is judged by,
starting from EM's borders and never making a state shorter than :data:`MIN_SHARE` of the mean.

The residual is summed over the dims scaled by their spread (metres and radians weigh alike) and
computed on the samples' weighted means in :data:`BINS` equal time bins (the demos' mean motion:
on a common grid, the least-squares fit to all demos is the fit to their mean), and minimised by
Powell's method (scipy) over the log-lengths of the states.
"""

from __future__ import annotations

import numpy as np

from kinteach.hmm.blend import segment_bounds, smooth_weights

#: Time bins the samples are averaged in before the fit (at most one per sample period).
BINS = 200
#: No state gets shorter than this share of the mean state length: the borders follow the
#: motion's corners without making a state so short that its line turns steep (a tighter floor,
#: 0.2, let a 10-state dance primitive's peak acceleration rise 1.5x; docs/reproduction.md).
MIN_SHARE = 0.5
#: Powell's tolerance on the log-lengths (a 1 % change of a length) and on the residual.
XTOL = 1e-2
FTOL = 1e-6
#: Powell iterations at most (each a line search along every direction): the borders need to
#: improve on EM's, not to reach the last digit of the optimum.
SWEEPS = 3


def blend_residual(t: np.ndarray, S: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Weighted sum of squared residuals of the lines fitted through the blend of the states
    spanning ``[lo_i, hi_i]`` (``kinteach.hmm.lines.blended_lines``' fit, without its
    covariances).

    Args:
        t: (n,) times [s]. S: (n, D) samples (scaled). w: (n,) sample weights.
        lo, hi: (N,) each state's start and end [s].
    """
    tmu, ttS = 0.5 * (lo + hi), (hi - lo) ** 2 / 12.0
    zeta = smooth_weights(t, *segment_bounds(tmu, ttS))
    N = zeta.shape[1]
    Phi = np.concatenate([zeta, zeta * (t[:, None] - tmu[None])], axis=1)  # (n, 2N)
    Pw = Phi * w[:, None]
    G = Pw.T @ Phi
    G[np.diag_indices_from(G)] += 1e-10 * max(float(np.trace(G)) / (2 * N), 1e-300)
    R = S - Phi @ np.linalg.solve(G, Pw.T @ S)  # (n, D)
    return float(w @ (R * R).sum(axis=1))


def spread(S: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(D,) each dim's weighted standard deviation (at least 1e-12)."""
    m = w @ S / w.sum()
    return np.maximum(np.sqrt(w @ (S - m) ** 2 / w.sum()), 1e-12)


def binned(
    t: np.ndarray, S: np.ndarray, w: np.ndarray, a: float, total: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples' weighted mean time and value in each of :data:`BINS` equal bins of
    ``[a, a + total]`` that holds any weight, and the bins' weights."""
    k = np.clip(((t - a) / total * BINS).astype(np.int64), 0, BINS - 1)
    W = np.bincount(k, weights=w, minlength=BINS)
    keep = W > 0
    tb = np.bincount(k, weights=w * t, minlength=BINS)[keep] / W[keep]
    Sb = np.column_stack(
        [np.bincount(k, weights=w * x, minlength=BINS)[keep] / W[keep] for x in S.T]
    )
    return tb, Sb, W[keep]


def fitted_borders(
    t: np.ndarray, S: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The states' extents (start, end) (N,) [s] with the inner borders moved to where the
    blend of lines fits the samples best (module docstring); EM's extents if that is no better.

    Args:
        t: (n,) times [s] on the aligned axis. S: (n, D) the spatial samples. w: (n,) weights.
        lo, hi: (N,) EM's extents, consecutive states meeting (``hi_i = lo_{i+1}``).
    """
    from scipy.optimize import minimize

    N = len(lo)
    if N < 2:
        return lo, hi
    a, total = float(lo[0]), float(hi[-1] - lo[0])
    t, S, w = binned(t, S / spread(S, w), w, a, total)
    floor = MIN_SHARE / N  # share of the whole span

    def extents(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = np.exp(np.r_[z, 0.0] - max(float(z.max(initial=0.0)), 0.0))
        share = floor + (1.0 - N * floor) * e / e.sum()
        edges = a + total * np.r_[0.0, np.cumsum(share)]
        return edges[:-1], edges[1:]

    length = np.maximum(hi - lo, 1e-9)
    share0 = np.maximum(length / length.sum() - floor, 1e-9)
    z0 = np.log(share0[:-1] / share0[-1])
    cost = lambda z: blend_residual(t, S, w, *extents(z))  # noqa: E731
    res = minimize(
        cost, z0, method="Powell", options={"xtol": XTOL, "ftol": FTOL, "maxiter": SWEEPS}
    )
    if not res.fun < cost(z0):
        return lo, hi
    return extents(res.x)
