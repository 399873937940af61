"""Where the states of an aligned primitive meet: the borders the blend of lines fits best.

On an aligned axis EM finds the segmentation (each state's extent the mean of its Viterbi runs,
``kinteach.hmm.batch.run_extents``), and the states' lines are then fitted through the smooth
blend (``kinteach.hmm.lines.blended_lines``). EM places a border where the joint Gaussians over
``[t, s]`` trade off best, which is not where a blend of straight lines follows a curved motion
best: with few states the generated mean cuts the demonstrations' corners. This step moves the
inner borders (the first start and the last end stay) to minimise the residual of the lines'
weighted least-squares fit through the blend, the quantity the generated mean is judged by,
starting from EM's borders and never making a state shorter than :data:`MIN_SHARE` of the mean.

The residual is summed over the dims scaled by their spread (metres and radians weigh alike) and
computed on the samples' weighted means in :data:`BINS` equal time bins (the demos' mean motion:
on a common grid, the least-squares fit to all demos is the fit to their mean), and minimised by
a compass search on the borders (``fitted_borders``): the residual is cheap and the borders few
and bounded, and importing scipy.optimize would cost ``kinteach learn`` more start-up than the
whole search takes (docs/reproduction.md).
"""

from __future__ import annotations

import numpy as np

from kinteach.hmm.blend import segment_bounds, smooth_weights

#: Equal time bins the samples are averaged in before the fit.
BINS = 200
#: No state gets shorter than this share of the mean state length (or than EM made it): the
#: borders follow the motion's corners without making a state so short that its line turns
#: steep (a floor of 0.2 let a 10-state dance primitive's peak acceleration rise 1.5x;
#: docs/reproduction.md).
MIN_SHARE = 0.5
#: The compass search's first and last step, as shares of the mean state length.
FIRST_STEP = 0.25
LAST_STEP = 0.01


def blend_residual(
    t: np.ndarray, S: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> float:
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

    A compass search: each inner border in turn tries a step of ``h`` later and earlier and
    keeps the first that lowers the residual and leaves every state at least the floor long;
    after a pass without a gain ``h`` halves, from :data:`FIRST_STEP` to :data:`LAST_STEP` of
    the mean state length. Deterministic, a few hundred residuals for 20 states.

    Args:
        t: (n,) times [s] on the aligned axis. S: (n, D) the spatial samples. w: (n,) weights.
        lo, hi: (N,) EM's extents, consecutive states meeting (``hi_i = lo_{i+1}``).
    """
    N = len(lo)
    if N < 2:
        return lo, hi
    a, end = float(lo[0]), float(hi[-1])
    tb, Sb, wb = binned(t, S / spread(S, w), w, a, end - a)
    mean_len = (end - a) / N
    b = np.asarray(hi[:-1], dtype=float).copy()
    floor = min(MIN_SHARE * mean_len, float(np.diff(np.r_[a, b, end]).min()))  # EM's may be less

    def residual(b: np.ndarray) -> float:
        edges = np.r_[a, b, end]
        return blend_residual(tb, Sb, wb, edges[:-1], edges[1:])

    best = residual(b)
    h = FIRST_STEP * mean_len
    while h >= LAST_STEP * mean_len:
        gained = False
        for i in range(N - 1):
            for step in (h, -h):
                c = b.copy()
                c[i] += step
                lengths = np.diff(np.r_[a, c, end])
                if np.all(lengths >= floor) and (r := residual(c)) < best:
                    b, best, gained = c, r, True
                    break
        if not gained:
            h *= 0.5
    edges = np.r_[a, b, end]
    return edges[:-1], edges[1:]
