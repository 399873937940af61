"""Temporal statistics from the Viterbi alignment, and the joint covariance made PD.

[Lee2011] IV-A: after EM on the spatial data, the Viterbi path ``q(t)`` of every sequence
assigns each sample to a state; "by using the affiliated temporal data to each state, the
temporal mean tmu and variance ttS for each state is estimated. Then, from tO and sO, the
covariance tsS for each state is calculated." With sequence weights ``w^e`` and (for M > 1)
the component responsibilities within the owning state ``r_m(t)``:

    omega_im(t) = w^e [q(t) = i] r_m(t)
    tmu_im = sum omega t / sum omega,  ttS_im = sum omega (t - tmu)^2 / sum omega + dt^2 / 12
    tsS_im = sum omega (t - tmu)(s - s_bar) / sum omega,  s_bar = the owned samples' mean

``dt^2 / 12`` is the variance of one sample period (a state owning one sample still spans dt).
A component that owns no sample in any sequence (Viterbi may end before the last states) takes
the same statistics weighted by the posterior ``gamma`` instead.

``ssS`` comes from EM and ``tsS`` from Viterbi, so the joint ``Sigma`` can be indefinite. It
is PD iff the squared generalised correlation ``rho^2 = tsS^T ssS^-1 tsS / ttS < 1`` (the
Schur complement ``ssS - stS ttS^-1 tsS`` is then PD). Where ``rho^2 > MAX_RHO2``, tsS is
scaled by ``sqrt(MAX_RHO2 / rho^2)``; nothing else changes.
"""

from __future__ import annotations

import numpy as np

#: Largest squared time-space correlation kept; above it tsS is shrunk (Schur complement PD
#: with at least this margin: ssS - stS tsS / ttS >= (1 - MAX_RHO2) ssS along tsS).
MAX_RHO2 = 1.0 - 1e-6
#: A component with less total weight than this owns no samples.
EMPTY_WEIGHT = 1e-12


def temporal_stats(
    t: np.ndarray,
    X: np.ndarray,
    owner: np.ndarray,
    soft: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """tmu (N, M) [s], ttS (N, M) [s^2], tsS (N, M, D) [s x units] from weighted ownership.

    Args:
        t: (L,) sample times, seconds from each sequence's start.
        X: (L, D) spatial samples.
        owner: (L, N, M) weights omega_im(t) from the Viterbi path.
        soft: (L, N, M) posterior weights, used for components that own nothing.
        dt: sample period [s].
    """
    n = owner.sum(axis=0)  # (N, M)
    use = np.where((n > EMPTY_WEIGHT)[None], owner, soft)
    n = use.sum(axis=0)
    n = np.where(n > 0, n, 1.0)
    tmu = np.einsum("lnm,l->nm", use, t) / n
    dtau = t[:, None, None] - tmu[None]  # (L, N, M)
    ttS = np.einsum("lnm,lnm->nm", use, dtau**2) / n + dt**2 / 12.0
    s_bar = np.einsum("lnm,ld->nmd", use, X) / n[..., None]
    tsS = np.einsum("lnm,ld->nmd", use * dtau, X) / n[..., None]
    tsS -= np.einsum("lnm,l->nm", use * dtau, np.ones_like(t))[..., None] * s_bar / n[..., None]
    return tmu, ttS, tsS


def joint_covariance(ttS: np.ndarray, tsS: np.ndarray, ssS: np.ndarray) -> np.ndarray:
    """(..., 1+D, 1+D) ``[[ttS, tsS], [stS, ssS]]`` with tsS shrunk where needed for PD."""
    rho2 = np.einsum("...d,...d->...", tsS, np.linalg.solve(ssS, tsS[..., None])[..., 0]) / ttS
    scale = np.where(rho2 > MAX_RHO2, np.sqrt(MAX_RHO2 / np.maximum(rho2, 1e-300)), 1.0)
    v = tsS * scale[..., None]
    D = ssS.shape[-1]
    Sigma = np.empty(ssS.shape[:-2] + (1 + D, 1 + D))
    Sigma[..., 0, 0] = ttS
    Sigma[..., 0, 1:] = v
    Sigma[..., 1:, 0] = v
    Sigma[..., 1:, 1:] = ssS
    return Sigma
