"""How generation weighs the states over time: eq. 1 as printed, or smooth.

A generated value is a responsibility-weighted sum of the states' regressions ([Lee2011]
eq. 2, 3). What sets the responsibilities decides whether the motion is smooth:

- ``eq1`` ([Lee2011] eq. 1 as printed): ``zeta_i(t)`` by forward-backward over the temporal
  sequence, with emissions ``N(t | tmu_i, ttS_i)`` and the HMM's pi and A. The left-to-right
  chain makes these switch from one state to the next within ~0.1-0.2 s whatever the states'
  temporal spread, so where adjacent regression lines disagree the mean steps.
- ``smooth`` (kinteach's default): the states as consecutive time segments, read from their
  temporal Gaussians (state i spans ``tmu_i +- sqrt(3 ttS_i)``, the uniform run with that mean
  and variance), each state's regression alone inside its segment, and a C2 transition (the
  quintic smoothstep) of half-width ``TRANSITION`` times the shorter neighbour's length across
  each border. The weights form a partition of unity with compact support, so mean and variance
  have no steps for any number of states, and a state acts on nothing outside its segment and
  its transitions: a refinement that adds a state from a teacher's touch on leaves the motion
  before the touch exactly as it was (``kinteach.hmm.segments``). Gaussian mixture regression's
  own weights (gmr, [Calinon2007]) are smooth too, but their tails reach every instant.

Both are computed here for a time variable ``x`` that is seconds (continuous method) or the
per-state phase (duration method, ``kinteach.hmm.phase``).
"""

from __future__ import annotations

import numpy as np

from kinteach.hmm.emission import LOG_2PI
from kinteach.hmm.inference import forward_backward

#: Half-width of the transition between two states, as a fraction of the shorter one's length:
#: 1/2, so the shorter state is never alone and its line blends into both neighbours'. Measured
#: in ``benchmarks/reproduction.py`` against 1/4 and 0.35: on the shipped pick demos the RMS
#: from the demos' mean falls from 7.6 to 5.2 mm at 10 states, 3.6 to 1.8 mm at 20.
TRANSITION = 0.5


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


def segment_bounds(xmu: np.ndarray, xxS: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The states' segments on the time variable, and the half-widths of the transitions.

    State i spans ``[xmu_i - sqrt(3 xxS_i), xmu_i + sqrt(3 xxS_i)]`` (the uniform run with its
    mean and variance); two neighbours meet half-way between the end of one and the start of the
    next. The transition at the border between states i-1 and i has the half-width
    ``TRANSITION * min(L_{i-1}, L_i)``, ``L = 2 sqrt(3 xxS)`` the states' own lengths.

    Args:
        xmu, xxS: (N,) each state's (moment-matched) mean and variance of the time variable.
    Returns:
        bounds (N + 1,): the first state's start, the N - 1 borders, the last state's end;
        r (N - 1,): the transitions' half-widths. A border may precede the one before it (a
        refinement's inserted state, ``kinteach.hmm.segments``): ``smooth_weights`` caps it.
    """
    half = np.sqrt(3.0 * np.asarray(xxS, dtype=float))  # (N,)
    lo, hi = xmu - half, xmu + half
    inner = 0.5 * (hi[:-1] + lo[1:])  # (N-1,); smooth_weights caps any disorder
    bounds = np.concatenate([[lo[0]], inner, [max(hi[-1], inner[-1] if len(inner) else hi[-1])]])
    r = TRANSITION * np.minimum(2.0 * half[:-1], 2.0 * half[1:])
    return bounds, r


def smoothstep(u: np.ndarray) -> np.ndarray:
    """The quintic ``6u^5 - 15u^4 + 10u^3`` on [0, 1], 0 below, 1 above (C2: its first and
    second derivatives vanish at both ends)."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


def smooth_weights(x: np.ndarray, bounds: np.ndarray, r: np.ndarray) -> np.ndarray:
    """zeta (T, N): a partition of unity over the states' segments with C2 transitions.

    ``S_i(x)`` (the weight of "state i or later") rises by ``smoothstep`` over
    ``[b_i - r_i, b_i + r_i]`` at each inner border b_i; ``zeta_i = S_i - S_{i+1}``. The S are
    made nonincreasing in i (a cumulative minimum), so the weights stay >= 0 where two
    transitions overlap. Every weight is exactly 0 outside its state's segment widened by the
    transitions: a state acts on nothing before its first transition starts.
    """
    N = len(bounds) - 1
    T = len(x)
    S = np.ones((T, N + 1))
    S[:, N] = 0.0
    if N > 1:
        b = bounds[1:-1]  # (N-1,)
        rr = np.maximum(r, 1e-12)
        S[:, 1:N] = smoothstep((x[:, None] - (b - rr)) / (2.0 * rr))
        S = np.minimum.accumulate(S, axis=1)
    return S[:, :-1] - S[:, 1:]


def within_state(
    zeta: np.ndarray, x: np.ndarray, xmu: np.ndarray, xxS: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """GMR weights h (T, N, M) ``zeta_i c_im N_im(x) / sum_m c_im N_im(x)`` of the components
    within each state (M = 1: h = zeta, exactly what the general form gives, without it)."""
    if c.shape[1] == 1:  # one Gaussian per state: its share of the state is 1
        return zeta[:, :, None].copy()
    logb, logNc = component_logpdf(x, xmu, xxS, c)
    return zeta[:, :, None] * np.exp(logNc - logb[:, :, None])
