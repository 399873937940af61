"""Trajectory and tube from a primitive ([Lee2011] IV-B and eq. 4, [Saveriano2015] III-A).

``continuous`` (default, [Lee2011] IV-B):
  Step 1, duration in samples of dt: ``T = tmu_N + (-3 + sqrt(1 + 48 ttS_N)) / 4`` with
  ``tmu_N = tmu/dt`` and ``ttS_N = ttS/dt^2`` of the last state; the time grid is
  ``t_k = k dt``, k = 0..round(T), so it ends at ``duration(model, dt)`` seconds.
  Step 2, the responsibilities on that grid, by the model's ``blend`` (``kinteach.hmm.blend``):
  ``eq1`` is eq. 1 as printed, ``zeta_i(t) = alpha_i(t) beta_i(t) / sum_j alpha_j(t) beta_j(t)``
  (the sum over all j; the paper prints j = i) by forward-backward over the temporal sequence
  alone, emissions ``b_i(t) = sum_m c_im N(t | tmu_im, ttS_im)`` and the HMM's pi and A;
  ``smooth`` weighs each state alone inside its time segment with C2 transitions between.
  Step 3, eqs. 2 and 3 (per component h_im; for eq1 ``h_im = zeta_i c_im N_im / b_i``):
  ``s(t) = sum h (smu + stS ttS^-1 (t - tmu))``, ``var(t) = sum h (diag(ssS) - stS ttS^-1 tsS)``.
``duration`` ([Saveriano2015] III-A, read as printed): a deterministic state sequence Q: start
  at argmax pi, stay ``d_i = 1 / (1 - a_ii)`` steps of the output dt (the paper prints a_ij; the
  expected stay of a geometric duration is 1/(1 - a_ii)), then go to ``argmax_{j != i} a_ij``.
  The last (absorbing, a_ii = 1) state stays ``sqrt(1 + 12 ttS/dt^2)`` steps, the length of a
  uniform run of samples with its temporal variance. The relative temporal sequence is the
  per-state phase ``tau = (k + 1/2) / d_i`` of each step (``kinteach.hmm.phase``); the output
  uses the phase Gaussians. ``eq1``: the responsibilities gamma by forward-backward on tau (they
  are returned), the output by GMR over the Gaussians of the state ``q(t)`` alone (steps where
  two states' regressions meet); ``smooth``: the states blended on the global phase
  ``phi = q(t) + tau``, state i spanning ``[i, i + 1)``, with the smooth blend's transitions.
Tube, eq. 4: ``delta(t) = 3 sqrt(var(t)) + epsilon`` per dim.

If ``dt`` differs from the model's, A is converted to the new step: ``a_ii' = a_ii^(dt/dt0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.hmm._errors import HMMInputError
from kinteach.hmm.blend import (
    TRANSITION,
    component_logpdf,
    eq1_weights,
    segment_bounds,
    smooth_weights,
    within_state,
)
from kinteach.hmm.model import BLENDS, HMM
from kinteach.hmm.phase import derived_phase, phase_of_path

METHODS = ("continuous", "duration")


@dataclass(frozen=True, slots=True)
class Trajectory:
    """A generated trajectory.

    Attributes:
        t: (T,) seconds from 0.
        mean: (T, D) conditional mean s(t), [Lee2011] eq. 2.
        var: (T, D) conditional variance per dim, eq. 3.
        tube: (T, D) tube radius delta = 3 sqrt(var) + epsilon, eq. 4.
        responsibilities: (T, N) zeta_i(t), eq. 1.
    """

    t: np.ndarray
    mean: np.ndarray
    var: np.ndarray
    tube: np.ndarray
    responsibilities: np.ndarray


def _check_dt(model: HMM, dt: float | None) -> float:
    dt = model.dt if dt is None else float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise HMMInputError(f"dt must be a positive number of seconds, got {dt!r}")
    return dt


def duration(model: HMM, dt: float | None = None) -> float:
    """Duration [s] of the primitive, [Lee2011] IV-B Step 1.

    ``T = tmu_N + (-3 + sqrt(1 + 48 ttS_N)) / 4`` in samples (``tmu_N = tmu/dt``,
    ``ttS_N = ttS/dt^2`` of the last state, moment-matched over its Gaussians), times dt.
    """
    dt = _check_dt(model, dt)
    mu, Sigma = model.state_gaussians()
    tmu_N = mu[-1, 0] / dt  # samples
    ttS_N = Sigma[-1, 0, 0] / dt**2  # samples^2
    return float(dt * (tmu_N + (-3.0 + np.sqrt(1.0 + 48.0 * ttS_N)) / 4.0))


def tube_radius(var: np.ndarray, epsilon) -> np.ndarray:
    """``delta = 3 sqrt(var) + epsilon`` ([Lee2011] eq. 4), var (T, D), epsilon scalar or (D,)."""
    var = np.asarray(var, dtype=float)
    eps = np.asarray(epsilon, dtype=float)
    if not np.all(np.isfinite(eps)) or np.any(eps < 0):
        raise HMMInputError(f"epsilon must be finite and >= 0, got {epsilon!r}")
    return 3.0 * np.sqrt(np.maximum(var, 0.0)) + eps


def transition_at(model: HMM, dt: float) -> np.ndarray:
    """A for steps of dt: ``a_ii' = a_ii^(dt/dt0)``, ``a_i,i+1' = 1 - a_ii'`` (A if same dt)."""
    if dt == model.dt:
        return np.array(model.transition)
    A = np.array(model.transition)
    N = A.shape[0]
    stay = np.diagonal(A) ** (dt / model.dt)
    out = np.diag(stay)
    moves = np.diagonal(A, 1) > 0
    out[np.arange(N - 1), np.arange(1, N)] = np.where(moves, 1.0 - stay[:-1], 0.0)
    out[np.arange(N - 1)[~moves], np.arange(N - 1)[~moves]] = 1.0
    return out


def regression(
    x: np.ndarray, h: np.ndarray, xmu: np.ndarray, xxS: np.ndarray, xsS: np.ndarray, model: HMM
) -> tuple[np.ndarray, np.ndarray]:
    """GMR mean (T, D) and conditional variance (T, D), [Lee2011] eqs. 2 and 3, on the time
    variable x (T,) with its (N, M) means xmu, variances xxS and (N, M, D) covariances xsS."""
    smu, ssS = model.spatial()
    slope = xsS / xxS[..., None]  # (N, M, D): stS ttS^-1
    d = x[:, None, None] - xmu[None]  # (T, N, M)
    mean = np.einsum("tnm,nmd->td", h, smu) + np.einsum("tnm,nmd->td", h * d, slope)
    cvar = np.diagonal(ssS, axis1=-2, axis2=-1) - xsS * slope  # (N, M, D)
    var = np.einsum("tnm,nmd->td", h, cvar)
    return mean, var


def responsibilities(model: HMM, t: np.ndarray, A: np.ndarray, blend: str) -> tuple:
    """zeta (T, N) and GMR weights h (T, N, M) on the seconds grid t (``kinteach.hmm.blend``)."""
    tmu, ttS, _ = model.temporal()
    if blend == "eq1":
        return eq1_weights(t, tmu, ttS, model.weights, model.initial, A)
    mu, Sigma = model.state_gaussians()
    zeta = smooth_weights(t, *segment_bounds(mu[:, 0], Sigma[:, 0, 0]))
    return zeta, within_state(zeta, t, tmu, ttS, model.weights)


def state_sequence(model: HMM, dt: float) -> np.ndarray:
    """Deterministic state sequence Q ([Saveriano2015] III-A) on a grid of dt."""
    A = model.transition
    _, Sigma = model.state_gaussians()
    q = int(np.argmax(model.initial))
    Q: list[int] = []
    for _ in range(model.n_states):
        a_ii = A[q, q]
        if a_ii < 1.0:
            d = 1.0 / (1.0 - a_ii) * model.dt  # expected stay [s]
        else:
            d = np.sqrt(1.0 + 12.0 * Sigma[q, 0, 0] / model.dt**2) * model.dt
        Q.extend([q] * max(1, int(round(d / dt))))
        if a_ii >= 1.0:
            break
        others = A[q].copy()
        others[q] = -1.0
        q = int(np.argmax(others))
    return np.array(Q, dtype=np.int64)


def phase_model(model: HMM) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """tau_mu (N, M), tau_tau S (N, M), tau_s S (N, M, D): learned, or derived for old files."""
    if model.phase_means is not None and model.phase_covariances is not None:
        mu, S = model.phase_means, model.phase_covariances
    else:
        mu, S = derived_phase(model.means, model.covariances)
    return mu[..., 0], S[..., 0, 0], S[..., 0, 1:]


def phase_sequence(Q: np.ndarray) -> np.ndarray:
    """(T,) tau of every step of Q: ``(k + 1/2) / d`` within each state's run of d steps."""
    return phase_of_path(Q, np.array([len(Q)]))


def _duration_method(model: HMM, dt: float, blend: str):
    """[Saveriano2015] III-A: Q, its relative temporal sequence, responsibilities, GMR."""
    Q = state_sequence(model, dt)  # (T,)
    tau = phase_sequence(Q)  # (T,) in (0, 1) within each state
    xmu, xxS, xsS = phase_model(model)  # (N, M), (N, M), (N, M, D)
    if blend == "eq1":
        # as printed: forward-backward on tau gives gamma; the output is GMR within q(t)
        zeta, _ = eq1_weights(tau, xmu, xxS, model.weights, model.initial, transition_at(model, dt))
        _, logNc = component_logpdf(tau, xmu, xxS, model.weights)  # (T, N, M)
        k = np.arange(len(Q))
        h = np.zeros_like(logNc)
        h[k, Q] = np.exp(logNc[k, Q] - logNc[k, Q].max(axis=1, keepdims=True))
        h /= h.sum(axis=(1, 2), keepdims=True)
        return tau, h, xmu, xxS, xsS, zeta
    # smooth: the states blended on the global phase phi = i + tau, state i spanning [i, i + 1)
    phi = Q + tau  # (T,)
    N = model.n_states
    gmu = xmu + np.arange(N)[:, None]  # (N, M) each state's phase mean on phi
    bounds = np.arange(N + 1, dtype=float)
    zeta = smooth_weights(phi, bounds, np.full(N - 1, TRANSITION))
    return phi, within_state(zeta, phi, gmu, xxS, model.weights), gmu, xxS, xsS, zeta


def generate(
    model: HMM,
    *,
    method: str = "continuous",
    dt: float | None = None,
    epsilon: float | np.ndarray = 0.0,
    blend: str | None = None,
) -> Trajectory:
    """Generate the mean trajectory, its conditional variance and the tube.

    Args:
        model: the primitive.
        method: ``"continuous"`` ([Lee2011] IV-B) or ``"duration"`` ([Saveriano2015] III-A).
        dt: sample period [s] of the output (default the model's).
        epsilon: minimum tube allowance (dims' units), scalar or (D,).
        blend: ``"smooth"`` or ``"eq1"`` (``kinteach.hmm.blend``); default the model's own.
    """
    if method not in METHODS:
        raise HMMInputError(f"method must be one of {METHODS}, got {method!r}")
    blend = model.blend if blend is None else blend
    if blend not in BLENDS:
        raise HMMInputError(f"blend must be one of {BLENDS}, got {blend!r}")
    dt = _check_dt(model, dt)
    if method == "continuous":
        n = max(2, int(round(duration(model, dt) / dt)) + 1)
        t = np.arange(n) * dt  # (T,) s
        zeta, h = responsibilities(model, t, transition_at(model, dt), blend)
        tmu, ttS, tsS = model.temporal()
        mean, var = regression(t, h, tmu, ttS, tsS, model)
    else:
        x, h, xmu, xxS, xsS, zeta = _duration_method(model, dt, blend)
        t = np.arange(len(x)) * dt
        mean, var = regression(x, h, xmu, xxS, xsS, model)
    return Trajectory(t, mean, var, tube_radius(var, epsilon), zeta)
