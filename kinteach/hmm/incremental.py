"""Incremental refinement with a forgetting factor ([Lee2011] IV-C, [Saveriano2015] III-B).

Two sequences: the new demonstration with weight ``eta`` and the trajectory generated from the
current model (continuous method, on the model's dt) with weight ``1 - eta``. Weighted
Baum-Welch starting from the old parameters gives pi, A, c, smu and ssS (the standard M-step,
covariance about the updated mean); the Viterbi paths of both weighted sequences give the new
tmu, ttS and tsS (``kinteach.hmm.learn.temporal_model``).

Rules this module adds, where the papers are silent:

- ``eta = 0`` means "no weight on the new data": the model is returned unchanged. Weighted EM
  on the generated trajectory alone is not an exact fixpoint (the generated mean is smoother
  than the demos EM saw, so ssS shrinks and tmu/ttS move with the Viterbi alignment). Measured
  on 5 demos x 400 samples, 6 states: the generated mean moves by 1.3 mm and the conditional
  variance (the tube) drops to ~26 % (``tests/hmm/test_incremental.py``); the rule avoids it.
- A new demo sampled at another period is resampled (linear interpolation) onto the model's
  dt, so A keeps its meaning.
- Correction window ``(t0, t1)`` [s from the primitive's start]: the *time support* of state i
  is ``[tmu_i - 2 sqrt(ttS_i), tmu_i + 2 sqrt(ttS_i)]`` (its moment-matched temporal
  Gaussian, about 95 %). States whose support does not overlap the window are frozen: EM holds
  them fixed, and they keep all their old parameters bitwise (means, covariances, weights, A
  row, pi entry). The pi entries of the updated states are re-normalised to the mass the frozen
  ones leave; their A rows come out of the M-step normalised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinteach.hmm._errors import HMMInputError
from kinteach.hmm.em import SpatialParams, baum_welch, ridge
from kinteach.hmm.generate import generate
from kinteach.hmm.learn import pool, temporal_model
from kinteach.hmm.model import HMM

#: Time-support half width in temporal standard deviations.
SUPPORT_SIGMAS = 2.0
#: Relative difference of sample periods below which a demo is used as sampled.
DT_REL_TOL = 1e-6


@dataclass(frozen=True, slots=True)
class RefineReport:
    """How a refinement went.

    Attributes:
        log_likelihoods: weighted total log-likelihood [nats] per EM iteration.
        iterations: M-steps done. converged: relative tolerance met. fell: a fall happened.
        updated_states: states whose parameters changed (all of them without a window).
        window: the correction window [s] used, or None.
    """

    log_likelihoods: tuple[float, ...]
    iterations: int
    converged: bool
    fell: bool
    updated_states: tuple[int, ...]
    window: tuple[float, float] | None


def time_support(model: HMM) -> np.ndarray:
    """(N, 2) ``tmu_i -/+ SUPPORT_SIGMAS sqrt(ttS_i)`` [s] of each state's temporal Gaussian."""
    mu, Sigma = model.state_gaussians()
    half = SUPPORT_SIGMAS * np.sqrt(Sigma[:, 0, 0])
    return np.stack([mu[:, 0] - half, mu[:, 0] + half], axis=1)


def states_in_window(model: HMM, window: tuple[float, float] | None) -> np.ndarray:
    """(N,) bool: the state's time support overlaps the window (all True without one)."""
    if window is None:
        return np.ones(model.n_states, dtype=bool)
    sup = time_support(model)
    return (sup[:, 1] >= window[0]) & (sup[:, 0] <= window[1])


def _check(model: HMM, t, X, eta, window):
    eta = float(eta)
    if not np.isfinite(eta) or not 0.0 <= eta <= 1.0:
        raise HMMInputError(f"eta must be in [0, 1], got {eta!r}")
    t = np.asarray(t, dtype=float)
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2 or X.shape[1] != model.n_dims or t.shape != (X.shape[0],):
        raise HMMInputError(
            f"demo must be t (T,) and X (T, {model.n_dims}), got {t.shape} and {X.shape}"
        )
    if t.shape[0] < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise HMMInputError("demo t must be finite and strictly increasing, T >= 2")
    if not np.all(np.isfinite(X)):
        raise HMMInputError("demo X contains NaN or inf")
    if window is not None:
        t0, t1 = (float(v) for v in window)
        if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
            raise HMMInputError(f"window must be (t0, t1) with t0 < t1 [s], got {window!r}")
        window = (t0, t1)
    t = t - t[0]
    dt = float(np.median(np.diff(t)))
    if abs(dt - model.dt) > DT_REL_TOL * model.dt:
        tn = np.arange(0.0, t[-1] + 0.5 * model.dt, model.dt)
        tn = tn[tn <= t[-1]]
        X = np.column_stack([np.interp(tn, t, x) for x in X.T])
        t = tn
    if len(t) < model.n_states:
        raise HMMInputError(
            f"demo has {len(t)} samples at the model's dt; {model.n_states} states need as many"
        )
    return t, X, eta, window


def refine(
    model: HMM,
    t: np.ndarray,
    X: np.ndarray,
    *,
    eta: float,
    window: tuple[float, float] | None = None,
    max_iter: int = 50,
    tol: float = 1e-6,
) -> tuple[HMM, RefineReport]:
    """One incremental refinement of ``model`` with the demo ``(t (T,) [s], X (T, D))``.

    Args:
        eta: forgetting factor in [0, 1]: the weight of the new demo (0 leaves the model
            unchanged, 1 follows the demo).
        window: correction window (t0, t1) [s from the start]; states whose time support
            lies outside keep their old parameters bitwise (see the module docstring).
        max_iter, tol: EM limits (relative tolerance on the log-likelihood).
    Returns:
        The new model (a new object; the input is not modified) and the RefineReport.
    Raises:
        HMMInputError (a ValueError): eta outside [0, 1], bad shapes, bad window.
    """
    t, X, eta, window = _check(model, t, X, eta, window)
    update = states_in_window(model, window)
    if eta == 0.0 or not np.any(update):
        return model, RefineReport((), 0, True, False, (), window)
    return _refit(model, t, X, eta, update, window, max_iter, tol)


def _refit(model, t, X, eta, update, window, max_iter, tol) -> tuple[HMM, RefineReport]:
    """The weighted-EM refinement proper (also run with eta = 0 by the tests, to measure the
    drift that ``refine`` avoids)."""
    gen = generate(model, method="continuous", dt=model.dt)
    data = pool([(t, X), (gen.t, gen.mean)], weights=[eta, 1.0 - eta])
    smu, ssS = model.spatial()
    old = SpatialParams(
        np.array(model.initial),
        np.array(model.transition),
        np.array(model.weights),
        np.array(smu),
        np.array(ssS),
    )
    frozen = ~update
    r = ridge(data.X, np.repeat(data.seq_w, data.lengths))

    def reseed(i: int, m: int):
        return old.mu[i, m], old.Sigma[i, m]

    p, log = baum_welch(
        data.X,
        data.lengths,
        data.seq_w,
        old,
        r,
        max_iter=max_iter,
        tol=tol,
        reseed=reseed,
        frozen=frozen,
    )
    new = temporal_model(data, p, model.dt)
    means, Sigma = np.array(new.means), np.array(new.covariances)
    c, A = np.array(new.weights), np.array(new.transition)
    means[frozen], Sigma[frozen] = model.means[frozen], model.covariances[frozen]
    c[frozen], A[frozen] = model.weights[frozen], model.transition[frozen]
    pi = np.array(model.initial)
    free_mass = 1.0 - pi[frozen].sum()
    if p.pi[update].sum() > 0:
        pi[update] = p.pi[update] / p.pi[update].sum() * free_mass
    refined = HMM(pi, A, c, means, Sigma, model.dt)
    report = RefineReport(
        log.log_likelihoods,
        log.iterations,
        log.converged,
        log.fell,
        tuple(int(i) for i in np.flatnonzero(update)),
        window,
    )
    return refined, report
