"""Temporal alignment of demonstrations onto one common time axis (kinteach's own step).

People do not repeat a motion with the same timing: one demonstration is 20 % slower, another
hesitates before the grasp. Learned on raw seconds, the states' temporal Gaussians then mix
different phases of the motion and the generated mean is blurred by tens of millimetres
(measured in ``benchmarks/reproduction.py``). Before learning, each demonstration e is therefore
mapped by a monotone, smooth warp ``u = w_e(t)`` from its own seconds onto a common axis
``u in [0, T]``, T the demonstrations' median duration, and resampled there on one grid.

Modes:

- ``raw``: the papers' choice, seconds from each demo's start (no warp).
- ``scaled``: ``w_e(t) = t T / T_e``, linear time scaling to the common duration.
- ``aligned`` (default): dynamic time warping to a reference refined as a barycenter (DBA,
  [Petitjean2011]): start from the mean of the linearly scaled demos; then, ``ITERATIONS`` times,
  warp every demo onto the reference by DTW (dtaidistance, with a Sakoe-Chiba band) and take the
  warped demos' mean as the new reference. A DTW path is a staircase, not a warp a motion can
  follow, so each warp is made smooth and monotone: the path's mean reference index per demo
  sample is smoothed by a Gaussian of ``SMOOTH_FRACTION`` of the demo's length (ends padded by odd
  reflection), its steps clipped to ``[1/MAX_RATE, MAX_RATE]`` times the mean rate and summed
  again, and the result scaled to end at T. The distance is Euclidean on the dims scaled by their
  spread, so metres and radians weigh alike.

Every demo is first resampled on its own uniform grid (the median sample period of all demos),
so uneven sampling does not count as a change of speed. The warp of each demo is kept as
``WARP_KNOTS`` knots ``(t, u)`` for the primitive's provenance.

[Petitjean2011] F. Petitjean, A. Ketterlin, P. Gancarski, "A global averaging method for dynamic
time warping, with applications to clustering", Pattern Recognition 44(3), 2011.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinteach.hmm._errors import HMMInputError

MODES = ("aligned", "scaled", "raw")
#: Barycenter refinements of the reference (DBA converges in 2-3 on demos of one motion).
ITERATIONS = 3
#: Std of the Gaussian that smooths a warp's slope, as a fraction of the demo's length.
SMOOTH_FRACTION = 0.04
#: A warp runs at most this many times faster or slower than the demo's mean rate.
MAX_RATE = 3.0
#: DTW band half-width as a fraction of the longer sequence (plus the length difference).
BAND_FRACTION = 0.15
#: Longest sequence handed to DTW; longer ones are decimated (``dtw_warp``).
DTW_MAX_SAMPLES = 2000
#: Knots of each warp kept for provenance.
WARP_KNOTS = 21


def _rounded(a: np.ndarray) -> list[float]:
    return [round(float(v), 6) for v in a]


@dataclass(frozen=True, slots=True)
class TimeWarp:
    """A monotone map from a demo's seconds (from its start) to the common axis.

    Attributes:
        t: (K,) knots in the demo's time [s], increasing from 0.
        u: (K,) the same instants on the common axis [s], increasing from 0.
    """

    t: np.ndarray
    u: np.ndarray

    def as_dict(self) -> dict[str, list[float]]:
        """Knots rounded to 1 us, for a provenance record."""
        return {
            "t": [round(float(v), 6) for v in self.t],
            "u": [round(float(v), 6) for v in self.u],
        }


@dataclass(frozen=True, slots=True)
class Alignment:
    """Demonstrations on one time axis.

    Attributes:
        mode: one of ``MODES``.
        duration: T [s], the common axis' length (raw: the median duration).
        dt: the common sample period [s].
        sequences: ``[(u (n,), X (n, D)), ...]`` (raw: each demo's own t from 0).
        warps: one TimeWarp per demo.
    """

    mode: str
    duration: float
    dt: float
    sequences: tuple[tuple[np.ndarray, np.ndarray], ...]
    warps: tuple[TimeWarp, ...]

    def provenance(self) -> dict:
        """What a primitive records of its time axis."""
        return {
            "mode": self.mode,
            "duration_s": round(float(self.duration), 9),
            "sample_period_s": float(self.dt),
            "warps": [w.as_dict() for w in self.warps],
        }


def _uniform(t: np.ndarray, X: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(t, X) resampled on ``k dt`` from 0 to the demo's end (linear interpolation)."""
    t = t - t[0]
    n = int(np.floor(t[-1] / dt + 1e-9)) + 1
    tq = np.arange(n) * dt
    return tq, np.column_stack([np.interp(tq, t, x) for x in X.T])


def _resample_on(u_grid: np.ndarray, u: np.ndarray, X: np.ndarray) -> np.ndarray:
    """X sampled at the warped instants u, read on u_grid (T', D)."""
    return np.column_stack([np.interp(u_grid, u, x) for x in X.T])


def _gaussian_smooth(y: np.ndarray, sigma: float) -> np.ndarray:
    """(n,) zero-phase Gaussian smoothing with std sigma samples; the ends padded by odd
    reflection, so a straight line stays exactly as it is (no bias at the ends)."""
    if sigma <= 0.5 or len(y) < 3:
        return y
    r = min(int(np.ceil(3.0 * sigma)), len(y) - 1)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    head = 2.0 * y[0] - y[r:0:-1]
    tail = 2.0 * y[-1] - y[-2 : -r - 2 : -1]
    return np.convolve(np.concatenate([head, y, tail]), k, mode="valid")


def smooth_warp(jbar: np.ndarray, n_ref: int) -> np.ndarray:
    """(n,) a smooth, strictly increasing map from demo samples to reference samples.

    The DTW staircase ``jbar`` is smoothed by a Gaussian of ``SMOOTH_FRACTION`` of its length;
    its steps are then clipped to ``[1/MAX_RATE, MAX_RATE]`` times the mean rate and summed
    again, and the map is scaled to run from 0 to ``n_ref - 1``.

    Args:
        jbar: (n,) the mean reference index matched to each demo sample by DTW.
        n_ref: the reference's length.
    """
    n = len(jbar)
    if n < 2:
        return np.zeros(n)
    rate = (n_ref - 1) / (n - 1)  # mean reference samples per demo sample
    w = _gaussian_smooth(np.asarray(jbar, dtype=float), SMOOTH_FRACTION * n)
    steps = np.clip(np.diff(w), rate / MAX_RATE, rate * MAX_RATE)
    w = np.concatenate([[0.0], np.cumsum(steps)])
    return w * ((n_ref - 1) / w[-1])


def dtw_warp(F: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(n,) smooth monotone warp (in reference samples) of features F (n, D) onto R (m, D).

    Sequences longer than ``DTW_MAX_SAMPLES`` are decimated for the DTW (its cost matrix is
    n x m doubles) and the warp is read back at every sample; a warp smoothed over
    ``SMOOTH_FRACTION`` of the demo loses nothing by it.
    """
    n, m = len(F), len(R)
    kf, kr = -(-n // DTW_MAX_SAMPLES), -(-m // DTW_MAX_SAMPLES)  # ceil
    if kf > 1 or kr > 1:
        w = _dtw_warp(F[::kf], R[::kr]) * kr  # in reference samples
        idx = np.arange(0, n, kf)
        return np.interp(np.arange(n), idx, w) * ((m - 1) / max(w[-1], 1e-12) if w[-1] else 1.0)
    return _dtw_warp(F, R)


def _dtw_warp(F: np.ndarray, R: np.ndarray) -> np.ndarray:
    from dtaidistance import dtw_ndim

    n, m = len(F), len(R)
    band = abs(n - m) + max(2, int(BAND_FRACTION * max(n, m)))
    path = dtw_ndim.warping_path(
        np.ascontiguousarray(F, dtype=np.double),
        np.ascontiguousarray(R, dtype=np.double),
        window=band,
        use_c=True,
    )
    p = np.asarray(path, dtype=float)  # (P, 2): (demo index, reference index)
    jsum = np.bincount(p[:, 0].astype(np.int64), weights=p[:, 1], minlength=n)
    cnt = np.bincount(p[:, 0].astype(np.int64), minlength=n)
    return smooth_warp(jsum / np.maximum(cnt, 1), m)


def _mean_on(grid: np.ndarray, warped: list, uniform: list) -> np.ndarray:
    """(n, D) the warped demos' mean on the common grid."""
    return np.mean(
        [_resample_on(grid, u, X) for u, (_, X) in zip(warped, uniform, strict=True)], axis=0
    )


def _knots(t: np.ndarray, u: np.ndarray) -> TimeWarp:
    tk = np.linspace(0.0, t[-1], WARP_KNOTS)
    return TimeWarp(tk, np.interp(tk, t, u))


def _scale(X: np.ndarray) -> np.ndarray:
    s = X.std(axis=0)
    return np.where(s > 0, s, 1.0)


def align_demos(
    sequences: Sequence[tuple[np.ndarray, np.ndarray]], mode: str = "aligned"
) -> Alignment:
    """Map demonstrations ``[(t (T_e,) [s], X (T_e, D)), ...]`` onto one time axis.

    Raises:
        HMMInputError: unknown mode, fewer than two samples, non-increasing t.
    """
    if mode not in MODES:
        raise HMMInputError(f"time mode must be one of {MODES}, got {mode!r}")
    seqs = []
    for e, (t, X) in enumerate(sequences):
        t = np.asarray(t, dtype=float)
        X = np.asarray(X, dtype=float)
        X = X[:, None] if X.ndim == 1 else X
        if t.ndim != 1 or len(t) < 2 or X.shape[0] != len(t) or np.any(np.diff(t) <= 0):
            raise HMMInputError(f"sequence {e}: need increasing t (T,) and X (T, D), T >= 2")
        seqs.append((t - t[0], X))
    if not seqs:
        raise HMMInputError("no sequences given")
    dt = float(np.median(np.concatenate([np.diff(t) for t, _ in seqs])))
    T = float(np.median([t[-1] for t, _ in seqs]))
    if mode == "raw":
        warps = tuple(_knots(t, t) for t, _ in seqs)
        return Alignment(mode, T, dt, tuple(seqs), warps)
    uniform = [_uniform(t, X, dt) for t, X in seqs]
    n = max(2, int(round(T / dt)) + 1)
    grid = np.arange(n) * dt
    T = float(grid[-1])
    # linear scaling: u = t T / T_e
    warped = [t * (T / t[-1]) for t, _ in uniform]
    if mode == "aligned":
        scale = _scale(np.vstack([X for _, X in uniform]))
        R = np.mean(
            [_resample_on(grid, u, X) for u, (_, X) in zip(warped, uniform, strict=True)], 0
        )
        for _ in range(ITERATIONS):
            warped = [dtw_warp(X / scale, R / scale) * dt for _, X in uniform]
            R = np.mean(
                [_resample_on(grid, u, X) for u, (_, X) in zip(warped, uniform, strict=True)], 0
            )
    out = tuple((grid, _resample_on(grid, u, X)) for u, (_, X) in zip(warped, uniform, strict=True))
    warps = tuple(_knots(t, u) for u, (t, _) in zip(warped, uniform, strict=True))
    return Alignment(mode, T, dt, out, warps)


def align_to(
    reference: np.ndarray, dt: float, t: np.ndarray, X: np.ndarray, mode: str = "aligned"
) -> tuple[np.ndarray, np.ndarray, TimeWarp]:
    """One demo ``(t (T,) [s], X (T, D))`` onto the axis of ``reference`` (n, D) sampled every dt.

    ``aligned``: DTW to the reference, smooth monotone warp; ``scaled``: linear stretch to the
    reference's duration. Returns the grid (n,) [s], the demo on it (n, D) and the warp.
    """
    if mode not in ("aligned", "scaled"):
        raise HMMInputError(f"time mode must be 'aligned' or 'scaled', got {mode!r}")
    n = len(reference)
    grid = np.arange(n) * dt
    tu, Xu = _uniform(np.asarray(t, float), np.asarray(X, float), dt)
    if mode == "aligned" and len(tu) > 1:
        scale = _scale(np.vstack([Xu, reference]))
        u = dtw_warp(Xu / scale, reference / scale) * dt
    else:
        u = tu * (grid[-1] / tu[-1])
    return grid, _resample_on(grid, u, Xu), _knots(tu, u)
