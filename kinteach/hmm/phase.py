"""The per-state time of [Saveriano2015] III-A: a phase tau running 0 -> 1 within each state.

"To generate a smooth motion sequence from an HMM, a normalized time variable, linearly
varying from 0 to 1, is introduced for each state. Firstly, the correlation between temporal
and spatial data (tmu, ttS and tsS) is learned from the motion sO and the optimal Q* state
sequences." Along a demo's Viterbi path Q*, the k-th of the n samples that state i owns in a
row gets ``tau = (k + 1/2) / n``; the statistics of ``(tau, s)`` over the samples each state
owns (weighted like the seconds statistics, ``kinteach.hmm.temporal``) are the phase Gaussians
``[tau_mu, smu]``, ``[[tau_tau S, tau_s S], [s_tau S, ssS]]`` (ssS is EM's, as in seconds).

Because tau restarts in every state for every demo, it aligns the demos through the HMM's
segmentation: a demo that is slow in one state and fast in the next still maps each state's
part onto [0, 1]. A model without phase Gaussians (files written before kinteach 1.1) gets
them from the seconds statistics under the uniform-run reading ``tau = (t - tmu) / L + 1/2``,
``L = sqrt(12 ttS)``: ``tau_mu = 1/2``, ``tau_tau S = 1/12``, ``tau_s S = tsS / L``.
"""

from __future__ import annotations

import numpy as np

from kinteach.hmm.temporal import EMPTY_WEIGHT, joint_covariance, temporal_stats


def phase_of_path(path: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(L,) tau in (0, 1) of every sample: ``(k + 1/2) / n`` within each run of one state.

    Args:
        path: (L,) the Viterbi state of every sample of the concatenated sequences.
        lengths: (E,) the sequences' lengths.
    """
    tau = np.empty(len(path))
    start = 0
    for n_e in lengths:
        q = path[start : start + n_e]
        cut = np.flatnonzero(np.diff(q)) + 1  # first sample of each new run
        for a, b in zip(np.r_[0, cut], np.r_[cut, n_e], strict=True):
            tau[start + a : start + b] = (np.arange(b - a) + 0.5) / (b - a)
        start += n_e
    return tau


def phase_gaussians(
    path: np.ndarray,
    lengths: np.ndarray,
    X: np.ndarray,
    owner: np.ndarray,
    ssS: np.ndarray,
    seconds_means: np.ndarray,
    seconds_covariances: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Phase means (N, M, 1+D) and covariances (N, M, 1+D, 1+D) from the Viterbi ownership.

    Args:
        owner: (L, N, M) the weights omega_im(t) of the samples each component owns.
        ssS: (N, M, D, D) EM's spatial covariances.
        seconds_means, seconds_covariances: the model's seconds Gaussians, for components that
            own no sample (they take the derived phase statistics).
    """
    tau = phase_of_path(path, lengths)
    runs = np.bincount(path, minlength=owner.shape[1])
    n_typ = float(np.median(runs[runs > 0])) if np.any(runs > 0) else 1.0
    tmu, ttS, tsS = temporal_stats(tau, X, owner, owner, 1.0 / n_typ)
    d_mu, d_S = derived_phase(seconds_means, seconds_covariances)
    empty = owner.sum(axis=0) <= EMPTY_WEIGHT  # (N, M)
    tmu = np.where(empty, d_mu[..., 0], tmu)
    ttS = np.where(empty, d_S[..., 0, 0], ttS)
    tsS = np.where(empty[..., None], d_S[..., 0, 1:], tsS)
    means = np.concatenate([tmu[..., None], seconds_means[..., 1:]], axis=-1)
    return means, joint_covariance(ttS, tsS, ssS)


def derived_phase(means: np.ndarray, covariances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Phase Gaussians from seconds Gaussians under the uniform-run reading (module docstring).

    Args:
        means: (..., 1+D) ``[tmu, smu]``; covariances: (..., 1+D, 1+D).
    """
    ttS = covariances[..., 0, 0]
    L = np.sqrt(12.0 * ttS)  # (...,) s
    mu = np.array(means, dtype=float)
    mu[..., 0] = 0.5
    S = np.array(covariances, dtype=float)
    S[..., 0, 1:] = covariances[..., 0, 1:] / L[..., None]
    S[..., 1:, 0] = S[..., 0, 1:]
    S[..., 0, 0] = 1.0 / 12.0
    return mu, S
