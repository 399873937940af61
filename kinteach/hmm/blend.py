"""How generation weighs the states over time: eq. 1 as printed, or smooth.

A generated value is a responsibility-weighted sum of the states' regressions ([Lee2011]
eq. 2, 3). What sets the responsibilities decides whether the motion is smooth:

- ``eq1`` ([Lee2011] eq. 1 as printed): ``zeta_i(t)`` by forward-backward over the temporal
  sequence, with emissions ``N(t | tmu_i, ttS_i)`` and the HMM's pi and A. The left-to-right
  chain makes these switch from one state to the next within ~0.1-0.2 s whatever the states'
  temporal spread, so where adjacent regression lines disagree the mean steps.
- ``smooth`` (kinteach's default, the responsibilities of Gaussian mixture regression on time,
  as in gmr and [Calinon2007]): ``h_im(t) = p_i c_im N(t | tmu_im, ttS_im) / sum``, with the
  state prior ``p_i`` proportional to the time the state spans, ``sqrt(12 ttS_i)`` (a state
  that owns a uniform run of L seconds has ``ttS = L^2 / 12``), so every state peaks at the
  same height and the weights cross over at the state borders. The transition between two
  states of length L is a logistic of slope ~12 / L: it spans ~+-0.2 L and is infinitely
  differentiable, so mean and variance have no steps for any number of states.

Both are computed here for a time variable ``x`` that is seconds (continuous method) or the
per-state phase (duration method, ``kinteach.hmm.phase``).
"""

from __future__ import annotations

import numpy as np

from kinteach.hmm.emission import LOG_2PI
from kinteach.hmm.inference import forward_backward


def component_logpdf(
    x: np.ndarray, xmu: np.ndarray, xxS: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``log b_i(x)`` (T, N) and ``log c_im N(x | xmu_im, xxS_im)`` (T, N, M).

    Args:
        x: (T,) the time variable. xmu, xxS: (N, M) its means and variances. c: (N, M) weights.
    """
    with np.errstate(divide="ignore"):
        logc = np.log(c)
    d = x[:, None, None] - xmu[None]  # (T, N, M)
    logNc = -0.5 * (d**2 / xxS + np.log(xxS) + LOG_2PI) + logc
    mx = logNc.max(axis=2)
    logb = mx + np.log(np.exp(logNc - mx[..., None]).sum(axis=2))
    return logb, logNc


def eq1_weights(
    x: np.ndarray, xmu: np.ndarray, xxS: np.ndarray, c: np.ndarray, pi: np.ndarray, A: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """[Lee2011] eq. 1: zeta (T, N) by forward-backward on x, and the GMR weights h (T, N, M)
    ``zeta_i c_im N_im / b_i``."""
    logb, logNc = component_logpdf(x, xmu, xxS, c)
    zeta = forward_backward(logb, np.array([len(x)]), pi, A).gamma
    h = zeta[:, :, None] * np.exp(logNc - logb[:, :, None])
    return zeta, h


def smooth_weights(
    x: np.ndarray, xmu: np.ndarray, xxS: np.ndarray, c: np.ndarray, prior: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """GMR responsibilities ``h_im = p_i c_im N(x | xmu_im, xxS_im) / sum_jn (...)`` (T, N, M)
    and their state sums zeta (T, N).

    Args:
        prior: (N,) state priors p_i (any positive scale).
    """
    _, logNc = component_logpdf(x, xmu, xxS, c)
    logh = logNc + np.log(prior)[None, :, None]  # (T, N, M)
    mx = logh.max(axis=(1, 2), keepdims=True)
    h = np.exp(logh - mx)
    h /= h.sum(axis=(1, 2), keepdims=True)
    return h.sum(axis=2), h


def span_prior(xxS_state: np.ndarray) -> np.ndarray:
    """(N,) ``sqrt(12 xxS_i)``: the length of the uniform run with the state's variance."""
    return np.sqrt(12.0 * np.asarray(xxS_state, dtype=float))
