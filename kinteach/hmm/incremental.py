"""Incremental refinement with a forgetting factor ([Lee2011] IV-C, [Saveriano2015] III-B).

Two sequences: the new demonstration with weight ``eta`` and the trajectory generated from the
current model (continuous method, on the model's dt) with weight ``1 - eta``. Weighted
Baum-Welch starting from the old parameters gives pi, A, c, smu and ssS (the standard M-step,
covariance about the updated mean); the Viterbi paths of both weighted sequences give the new
tmu, ttS and tsS (``kinteach.hmm.batch.temporal_model``).

Rules this module adds, where the papers are silent:

- Alignment. IV-C aligns both sequences with the states by EM on their spatial data. That
  works for corrections inside the tube, but a correction larger than the states' spatial
  spread cannot be explained by the old Gaussians: the new demo's corrected part lands in
  whichever state is widest, the demo zips through the last states in its final samples, and
  the goal barely moves for 0 < eta < 1 (measured on the shipped demos, a 17 cm goal change
  against a 2 mm goal spread: 168 -> 165 -> 168 -> 178 mm from the new goal over three
  eta = 0.7 refinements). kinteach therefore aligns by time by default
  (``alignment="temporal"``): the state posteriors of both sequences come from the same
  temporal forward-backward that generates the motion ([Lee2011] eq. 1: emissions
  ``N(t | tmu_i, ttS_i)``, the model's pi and A, every sequence ending in the last state), and
  the M-step of IV-C then updates pi, A, smu and ssS from the weighted spatial data, once (the
  alignment does not depend on the spatial parameters). A state's new spatial mean is then
  ``(1 - eta)`` times the generated motion's plus ``eta`` times the demo's over the state's
  time, so the goal moves by about eta of the correction, and the tube widens where old and new
  motion differ. ``alignment="spatial"`` runs IV-C's weighted Baum-Welch on the spatial data
  as printed (with the end constraint), multiplied by the old temporal Gaussians as an anchor.
  Before a temporal alignment the demo is mapped onto the primitive's duration T, so both
  sequences give each state the same share of samples and the weights are exactly eta and
  1 - eta: a demo longer than T by at most ``RESCALE_TOL`` (a run log: the primitive plus its
  settling time) is cut at T; any other is stretched linearly in time to T.
- ``eta = 0`` means "no weight on the new data": the model is returned unchanged. Weighted EM
  on the generated trajectory alone is not an exact fixpoint (the generated mean is smoother
  than the demos EM saw, so ssS shrinks and tmu/ttS move with the Viterbi alignment). Measured
  on 5 demos x 400 samples, 6 states: the generated mean moves by 1.3 mm and the conditional
  variance (the tube) drops to ~26 % (``tests/hmm/test_incremental.py``); the rule avoids it.
- A new demo sampled at another period is resampled (linear interpolation) onto the model's
  dt, so A keeps its meaning.
- Correction window ``(t0, t1)`` [s from the primitive's start]: state i is *updated* when
  its responsibility in the motion the model generates (``zeta_i(t)`` of [Lee2011] eq. 1, on
  the model's dt) lies inside the window: ``max zeta_i(t) <= OUTSIDE_RESPONSIBILITY`` over the
  generated samples outside ``[t0, t1]`` and ``> OUTSIDE_RESPONSIBILITY`` somewhere inside.
  Every other state is frozen: it keeps all its old parameters bitwise (means, covariances,
  weights, A row, pi entry). The pi entries of the updated states are re-normalised to the
  mass the frozen ones leave; their A rows come out of the M-step normalised.
  Why responsibilities and not the temporal Gaussian's spread: the generated mean outside the
  window is ``sum_i zeta_i(t) (...)`` (eq. 2), so an updated state moves it by at most
  ``OUTSIDE_RESPONSIBILITY`` times its own change, and that is what seed 000 V-A asks ("the
  first 3 seconds ... before the interaction are left unchanged"). The temporal Gaussians are
  much wider than the responsibilities (which switch within ~0.1-0.2 s on a left-to-right
  HMM): with the earlier rule (update a state whose ``tmu_i +- 2 sqrt(ttS_i)`` overlaps the
  window) a teacher starting at 3.07 s updated the state that owns 1.3-3.05 s of the shipped
  pick-and-place and moved the motion before 3 s by 10-21 mm. The price is the other side:
  a state that owns time on both sides of ``t0`` stays as it was, so the refined motion
  switches from old to new at that state's end (a step of the size of the correction there,
  seen in ``kinteach experiment run a-goal``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from kinteach.hmm._errors import HMMInputError
from kinteach.hmm.batch import pool, temporal_model
from kinteach.hmm.em import SpatialParams, _restore, baum_welch, m_step, ridge
from kinteach.hmm.emission import mixture_logpdf
from kinteach.hmm.generate import generate
from kinteach.hmm.inference import forward_backward
from kinteach.hmm.model import HMM
from kinteach.hmm.segments import refit_segments

#: Time-support half width in temporal standard deviations (``time_support``; informative only).
SUPPORT_SIGMAS = 2.0
#: Largest generated responsibility an updated state may have outside the correction window.
OUTSIDE_RESPONSIBILITY = 0.01
#: Relative difference of sample periods below which a demo is used as sampled.
DT_REL_TOL = 1e-6
#: Relative duration difference above which a demo is stretched to the primitive's duration
#: for a temporal alignment.
RESCALE_TOL = 0.15
ALIGNMENTS = ("temporal", "spatial")


@dataclass(frozen=True, slots=True)
class RefineReport:
    """How a refinement went.

    Attributes:
        log_likelihoods: weighted total log-likelihood [nats] per EM iteration.
        iterations: M-steps done. converged: relative tolerance met. fell: a fall happened.
        updated_states: states whose parameters changed (all of them without a window).
        window: the correction window [s] used, or None.
        split_states: the two states (indices in the new model) a split at the window's start
            made of one (``kinteach.hmm.segments``), or ().
    """

    log_likelihoods: tuple[float, ...]
    iterations: int
    converged: bool
    fell: bool
    updated_states: tuple[int, ...]
    window: tuple[float, float] | None
    split_states: tuple[int, ...] = ()


def time_support(model: HMM) -> np.ndarray:
    """(N, 2) ``tmu_i -/+ SUPPORT_SIGMAS sqrt(ttS_i)`` [s] of each state's temporal Gaussian."""
    mu, Sigma = model.state_gaussians()
    half = SUPPORT_SIGMAS * np.sqrt(Sigma[:, 0, 0])
    return np.stack([mu[:, 0] - half, mu[:, 0] + half], axis=1)


def states_in_window(model: HMM, window: tuple[float, float] | None) -> np.ndarray:
    """(N,) bool: the state's generated responsibility lies inside the window (all True
    without one; the rule is in the module docstring)."""
    if window is None:
        return np.ones(model.n_states, dtype=bool)
    g = generate(model, method="continuous", dt=model.dt)
    inside = (g.t >= window[0]) & (g.t <= window[1])  # (T,)
    zeta = g.responsibilities  # (T, N)
    z_in = zeta[inside].max(axis=0) if inside.any() else np.zeros(model.n_states)  # (N,)
    z_out = zeta[~inside].max(axis=0) if (~inside).any() else np.zeros(model.n_states)
    return (z_in > OUTSIDE_RESPONSIBILITY) & (z_out <= OUTSIDE_RESPONSIBILITY)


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
    alignment: str = "temporal",
    dims=None,
) -> tuple[HMM, RefineReport]:
    """One incremental refinement of ``model`` with the demo ``(t (T,) [s], X (T, D))``.

    Args:
        eta: forgetting factor in [0, 1]: the weight of the new demo (0 leaves the model
            unchanged, 1 follows the demo).
        window: correction window (t0, t1) [s from the start]; states whose generated
            responsibility reaches outside it keep their old parameters bitwise (see the
            module docstring).
        max_iter, tol: EM limits (relative tolerance on the log-likelihood).
        alignment: "temporal" (default) or "spatial" (see the module docstring).
        dims: (D,) bool, the spatial dims to update (None: all). The others keep their means,
            their covariance block and their time-space regression slope in every state
            ([Lee2011] IV-D: "only newly corrected motion elements are updated ... to avoid
            decreasing the tube size for unnecessary parts"); see ``keep_dims``.
    Returns:
        The new model (a new object; the input is not modified) and the RefineReport.
    Raises:
        HMMInputError (a ValueError): eta outside [0, 1], bad shapes, bad window.
    """
    if alignment not in ALIGNMENTS:
        raise HMMInputError(f"alignment must be one of {ALIGNMENTS}, got {alignment!r}")
    t, X, eta, window = _check(model, t, X, eta, window)
    if dims is not None:
        dims = np.asarray(dims, dtype=bool)
        if dims.shape != (model.n_dims,):
            raise HMMInputError(f"dims must be {model.n_dims} booleans, got shape {dims.shape}")
    if eta == 0.0 or (dims is not None and not dims.any()):
        return model, RefineReport((), 0, True, False, (), window)
    if alignment == "temporal" and model.n_gaussians == 1:
        return _refit_segments(model, t, X, eta, window, dims)
    update = states_in_window(model, window)
    if not np.any(update):
        return model, RefineReport((), 0, True, False, (), window)
    if alignment == "spatial":
        new, rep = _refit(model, t, X, eta, update, window, max_iter, tol)
    else:
        new, rep = _refit_temporal(model, t, X, eta, update, window)
    if dims is not None and not dims.all():
        new = keep_dims(model, new, update, ~dims)
    return new, rep


def _on_clock(model: HMM, gen_t: np.ndarray, t: np.ndarray, X: np.ndarray):
    """The demo on the primitive's duration: cut at its end when at most ``RESCALE_TOL``
    longer (a run's settling), otherwise stretched linearly in time."""
    T_gen = float(gen_t[-1])
    if t[-1] > T_gen and t[-1] <= (1.0 + RESCALE_TOL) * T_gen:
        keep = t <= T_gen + 0.5 * model.dt
        return t[keep], X[keep]
    if T_gen > 0 and abs(t[-1] / T_gen - 1.0) > 1e-9:
        return t * (T_gen / t[-1]), X
    return t, X


def _refit_segments(model, t, X, eta, window, dims) -> tuple[HMM, RefineReport]:
    """The default for M = 1: refit on the primitive's clock (``kinteach.hmm.segments``)."""
    gen = generate(model, method="continuous", dt=model.dt)
    t, X = _on_clock(model, gen.t, t, X)
    r = ridge(np.vstack([X, gen.mean]), np.ones(len(X) + len(gen.mean)))
    keep = None if dims is None else ~dims
    fit = refit_segments(model, t, X, gen.t, gen.mean, eta, window, r, keep)
    if not fit.refit:
        return model, RefineReport((), 0, True, False, (), window)
    return fit.model, RefineReport((), 1, True, False, fit.refit, window, fit.split)


def keep_dims(old: HMM, new: HMM, update: np.ndarray, keep: np.ndarray) -> HMM:
    """``new`` with the spatial dims ``keep`` (D,) restored from ``old`` in the updated states.

    A kept dim keeps its mean, its covariance block with the other kept dims and its
    time-space regression slope ``tsS / ttS`` (so its generated motion follows the old one up to
    the states' new timing). The cross-covariances between kept and updated dims come from the
    refinement, halved until the spatial block is positive definite; then the joint covariance
    is made PD as in learning (``temporal.joint_covariance``).
    """
    from kinteach.hmm.temporal import joint_covariance

    means, Sigma = np.array(new.means), np.array(new.covariances)
    k = 1 + np.flatnonzero(keep)  # indices of the kept dims in [t, s]
    u = 1 + np.flatnonzero(~keep)
    for i in np.flatnonzero(update):
        for m in range(new.n_gaussians):
            mo, So = old.means[i, m], old.covariances[i, m]
            means[i, m, k] = mo[k]
            S = Sigma[i, m]
            S[np.ix_(k, k)] = So[np.ix_(k, k)]
            S[0, k] = S[k, 0] = So[0, k] * (S[0, 0] / So[0, 0])  # old slope, new ttS
            ss = S[1:, 1:]
            for _ in range(60):  # shrink the kept x updated cross terms until PD
                try:
                    np.linalg.cholesky(ss)
                    break
                except np.linalg.LinAlgError:
                    S[np.ix_(k, u)] *= 0.5
                    S[np.ix_(u, k)] *= 0.5
                    ss = S[1:, 1:]
            Sigma[i, m] = joint_covariance(S[0, 0], S[0, 1:], S[1:, 1:])
    return replace(new, means=means, covariances=Sigma)


def _spatial_params(model: HMM) -> SpatialParams:
    """Writable copies of the model's pi, A, c, smu, ssS (what EM and the M-step work on)."""
    smu, ssS = model.spatial()
    return SpatialParams(
        np.array(model.initial),
        np.array(model.transition),
        np.array(model.weights),
        np.array(smu),
        np.array(ssS),
    )


def temporal_anchor(model: HMM, t: np.ndarray) -> np.ndarray:
    """(L, N) ``log N(t | tmu_i, ttS_i)`` of each state's moment-matched temporal Gaussian."""
    mu, Sigma = model.state_gaussians()
    tmu, ttS = mu[:, 0], Sigma[:, 0, 0]  # (N,), (N,)
    d = t[:, None] - tmu[None, :]  # (L, N)
    return -0.5 * (d * d / ttS + np.log(2.0 * np.pi * ttS))


def _refit(
    model, t, X, eta, update, window, max_iter, tol, anchor=True
) -> tuple[HMM, RefineReport]:
    """The weighted-EM refinement proper (also run with eta = 0 by the tests, to measure the
    drift that ``refine`` avoids)."""
    gen = generate(model, method="continuous", dt=model.dt)
    data = pool([(t, X), (gen.t, gen.mean)], weights=[eta, 1.0 - eta])
    old = _spatial_params(model)
    frozen = ~update
    r = ridge(data.X, np.repeat(data.seq_w, data.lengths))
    log_extra = temporal_anchor(model, data.t) if anchor else None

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
        log_extra=log_extra,
    )
    new = temporal_model(data, p, model.dt, log_extra, blend=model.blend)
    summary = (log.log_likelihoods, log.iterations, log.converged, log.fell)
    return _assemble(model, new, p, update, window, summary)


def _assemble(model, new: HMM, p, update, window, log) -> tuple[HMM, RefineReport]:
    """The refined HMM with the frozen states' parameters copied back bitwise."""
    frozen = ~update
    means, Sigma = np.array(new.means), np.array(new.covariances)
    c, A = np.array(new.weights), np.array(new.transition)
    means[frozen], Sigma[frozen] = model.means[frozen], model.covariances[frozen]
    c[frozen], A[frozen] = model.weights[frozen], model.transition[frozen]
    pi = np.array(model.initial)
    free_mass = 1.0 - pi[frozen].sum()
    if p.pi[update].sum() > 0:
        pi[update] = p.pi[update] / p.pi[update].sum() * free_mass
    pmu, pS = _phase_assembled(model, new, frozen)
    refined = HMM(pi, A, c, means, Sigma, model.dt, pmu, pS, model.blend)
    report = RefineReport(
        log[0], log[1], log[2], log[3], tuple(int(i) for i in np.flatnonzero(update)), window
    )
    return refined, report


def _phase_assembled(model: HMM, new: HMM, frozen: np.ndarray):
    """The new model's phase Gaussians with the frozen states' copied back (None if absent)."""
    if new.phase_means is None:
        return None, None
    pmu, pS = np.array(new.phase_means), np.array(new.phase_covariances)
    if model.phase_means is not None and model.phase_covariances is not None:
        pmu[frozen], pS[frozen] = model.phase_means[frozen], model.phase_covariances[frozen]
    return pmu, pS


def _refit_temporal(model, t, X, eta, update, window) -> tuple[HMM, RefineReport]:
    """Temporal alignment + one weighted M-step (the default; see the module docstring)."""
    gen = generate(model, method="continuous", dt=model.dt)
    t, X = _on_clock(model, gen.t, t, X)
    data = pool([(t, X), (gen.t, gen.mean)], weights=[eta, 1.0 - eta])
    old = _spatial_params(model)
    logT = temporal_anchor(model, data.t)  # (L, N) the alignment emissions
    post = forward_backward(logT, data.lengths, old.pi, old.A, end_state=True)
    logB, logNc = mixture_logpdf(data.X, old.c, old.mu, old.Sigma)  # for component shares
    r = ridge(data.X, np.repeat(data.seq_w, data.lengths))
    p, _ = m_step(data.X, data.lengths, data.seq_w, logB, logNc, post, old, r)
    p = _restore(p, old, ~update)
    new = temporal_model(data, p, model.dt, logT, spatial=False, blend=model.blend)
    ll = float(data.seq_w @ post.loglik)
    return _assemble(model, new, p, update, window, ((ll,), 1, True, False))
