"""Weighted multi-sequence Baum-Welch on the spatial data ([Lee2011] IV-C, [Rabiner1989]).

Sequence e carries the weight ``w^e``; every expected count is summed with it:

    pi_i   = sum_e w^e gamma^e_i(1) / sum_e w^e
    a_ij   = sum_e w^e sum_t xi^e_ij(t) / sum_e w^e sum_{t<T_e} gamma^e_i(t)
    c_im   = n_im / n_i,     n_im = sum_e w^e sum_t gamma^e_im(t)
    smu_im = sum_e w^e sum_t gamma^e_im(t) s^e(t) / n_im
    ssS_im = sum_e w^e sum_t gamma^e_im(t) (s^e(t) - smu_im)(s^e(t) - smu_im)^T / n_im + R

with the component responsibility ``gamma_im(t) = gamma_i(t) c_im N_im(s(t)) / b_i(s(t))`` and
the ridge ``R = n_bar diag(r) / n_im`` in the data's units (see ``ridge`` and ``log_prior``:
an exact MAP step, ``r`` for a component with the average count ``n_bar``). The covariance
uses the updated mean (the standard M-step; [Lee2011] prints the old one). Every sequence is
required to end in the last state (the left-to-right end constraint,
``inference.end_in_last_state``): a demo ends at the primitive's end, and a new demo whose
goal moved is still aligned with the last state.
The log-likelihood reported per iteration is ``sum_e w^e log P(O^e, q_T = N | lambda)`` for the
parameters going into that E-step; EM never decreases it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from kinteach.hmm.emission import mixture_logpdf
from kinteach.hmm.inference import forward_backward
from kinteach.hmm.scratch import release_scratch

#: Ridge relative to each dim's (weighted) data variance, added in every M-step. 1e-4 (the
#: usual choice) is a 2 mm std on 0.5 m reaches, above their sensor noise; 1e-5 is 0.6 mm.
RIDGE_REL = 1e-5
#: Absolute floor of the ridge in the data's units squared (a constant dim stays PD).
RIDGE_ABS = 1e-12
#: A component whose expected count is below this fraction of the average count is empty.
EMPTY_FRAC = 1e-3
#: A fall of the log-likelihood by more than this relative amount is reported as a fall
#: (smaller changes are float64 round-off of the sums over all samples).
FALL_TOL = 1e-10


@dataclass(frozen=True, slots=True)
class SpatialParams:
    """What EM estimates: pi (N,), A (N, N), c (N, M), mu (N, M, D), Sigma (N, M, D, D)."""

    pi: np.ndarray
    A: np.ndarray
    c: np.ndarray
    mu: np.ndarray
    Sigma: np.ndarray


@dataclass(frozen=True, slots=True)
class EMLog:
    """What happened in an EM run (see ``kinteach.hmm.batch.FitReport``)."""

    log_likelihoods: tuple[float, ...]
    objectives: tuple[float, ...]
    iterations: int
    converged: bool
    fell: bool
    fall_iteration: int | None
    reseeded: tuple[int, ...]


def ridge(X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(D,) ridge ``r_d = max(RIDGE_REL var_d, RIDGE_ABS)`` from the weighted data variance."""
    wn = w / w.sum()
    mean = wn @ X
    var = wn @ (X - mean) ** 2
    return np.maximum(RIDGE_REL * var, RIDGE_ABS)


def data_moments(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre x0 (D,) and the centred samples with their outer products side by side,
    ``[Xc, vec(Xc Xc^T)]`` (L, D + D*D), so the M-step's sums are one matmul.

    Centring at the data mean keeps ``sum g x x^T - n mu mu^T`` accurate: on 0.5 m reaches with
    mm spreads it loses ~5 of float64's 16 digits, far below the ridge.
    """
    L, D = X.shape
    x0 = X.mean(axis=0)
    XM = np.empty((L, D + D * D))
    Xc = np.subtract(X, x0, out=XM[:, :D])
    XM[:, D:] = (Xc[:, :, None] * Xc[:, None, :]).reshape(L, D * D)
    return x0, XM


def e_step(X: np.ndarray, lengths: np.ndarray, p: SpatialParams, log_extra=None):
    """Emissions and forward-backward (end constraint on): returns (logB, logNc, posterior).

    ``log_extra`` (L, N): a fixed log-emission factor multiplied into every state's spatial
    emission for the alignment (the refinement's temporal anchor, ``kinteach.hmm.incremental``);
    ``logB`` and ``logNc`` stay the spatial terms the M-step needs.
    """
    logB, logNc = mixture_logpdf(X, p.c, p.mu, p.Sigma)
    logE = logB if log_extra is None else logB + log_extra
    return logB, logNc, forward_backward(logE, lengths, p.pi, p.A, end_state=True)


def m_step(
    X: np.ndarray,
    lengths: np.ndarray,
    seq_w: np.ndarray,
    logB: np.ndarray,
    logNc: np.ndarray,
    post,
    old: SpatialParams,
    r: np.ndarray,
    moments: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[SpatialParams, np.ndarray]:
    """Weighted M-step. Returns the new parameters and the (N, M) expected counts n_im.

    ``moments`` = ``data_moments(X)``, computed once per EM run (else here).
    """
    N, M, D = old.mu.shape
    L = len(X)
    # State-major (K, L) responsibilities: gamma is the (L, N) view of an (N, L) array when it
    # comes from the state sweeps, so gT is contiguous and every sum below is one matmul.
    gT = post.gamma.T  # (N, L)
    if np.all(seq_w == 1.0):
        gwT = gT  # unweighted: skip a pass
    else:
        gwT = gT * np.repeat(seq_w, lengths)  # (N, L) weighted by each sample's sequence
    if M == 1:
        GT = gwT  # (K, L), K = N M
    else:
        resp = np.exp(np.transpose(logNc, (1, 2, 0)) - logB.T[:, None, :])  # (N, M, L)
        GT = (resp * gwT[:, None, :]).reshape(N * M, L)
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    pi = seq_w @ post.gamma[starts] / seq_w.sum()
    num = np.einsum("e,eij->ij", seq_w, post.xi)
    den = seq_w @ post.gamma_prev  # (N,)
    A = old.A.copy()
    rows = (den > 0) & (num.sum(axis=1) > 0)  # else no evidence: keep the old row
    A[rows] = num[rows] / num[rows].sum(axis=1, keepdims=True)  # = num / den up to round-off
    n = GT.sum(axis=1).reshape(N, M)  # (N, M) expected counts
    nz = np.where(n > 0, n, 1.0)
    x0, XM = moments if moments is not None else data_moments(X)
    S = GT @ XM  # (K, D + D*D): sum g x and sum g x x^T (centred at x0), one matmul
    mu_c = S[:, :D].reshape(N, M, D) / nz[..., None]  # means about x0
    # scatter about the new mean: sum g (x - mu)(x - mu)^T = sum g x x^T - n mu mu^T
    Sigma = S[:, D:].reshape(N, M, D, D) - nz[..., None, None] * (
        mu_c[..., :, None] * mu_c[..., None, :]
    )
    mu = mu_c + x0
    n_bar = n.sum() / (N * M)  # average expected count
    Sigma = (Sigma + n_bar * np.diag(r)) / np.maximum(n, EMPTY_FRAC * n_bar)[..., None, None]
    Sigma = 0.5 * (Sigma + np.swapaxes(Sigma, -1, -2))
    nstate = n.sum(axis=1, keepdims=True)
    c = np.where(nstate > 0, n / np.where(nstate > 0, nstate, 1.0), old.c)
    return SpatialParams(pi, A, c, mu, Sigma), n


def baum_welch(
    X: np.ndarray,
    lengths: np.ndarray,
    seq_w: np.ndarray,
    start: SpatialParams,
    r: np.ndarray,
    *,
    max_iter: int,
    tol: float,
    reseed: Callable[[int, int], tuple[np.ndarray, np.ndarray]] | None = None,
    frozen: np.ndarray | None = None,
    log_extra: np.ndarray | None = None,
) -> tuple[SpatialParams, EMLog]:
    """Run weighted Baum-Welch from ``start`` until the relative tolerance or ``max_iter``.

    Args:
        X: (L, D) all sequences' spatial samples, concatenated; lengths: (E,) samples each.
        seq_w: (E,) sequence weights w^e >= 0.
        r: (D,) ridge added to every covariance in every M-step.
        tol: converged when ``|ll_k - ll_{k-1}| <= tol |ll_k|`` and the step was not a fall.
        reseed: ``reseed(i, m) -> (mu, Sigma)`` for a component that went empty
            (its expected count fell below ``EMPTY_FRAC`` of the average); None keeps it.
        frozen: (N,) bool, states whose parameters (A row, c, mu, Sigma) are held fixed.
        log_extra: (L, N) fixed log-emission factor for the alignment (see ``e_step``); it
            does not depend on the estimated parameters, so EM stays monotone.
    """
    p = start
    N, M, _ = p.mu.shape
    lls: list[float] = []
    objs: list[float] = []
    n_bar = float(seq_w @ lengths) / (N * M)
    fell, fall_it, converged = False, None, False
    reseeded: set[int] = set()
    moments = data_moments(X)
    it = 0
    while it < max_iter:
        logB, logNc, post = e_step(X, lengths, p, log_extra)
        ll = float(seq_w @ post.loglik)
        lls.append(ll)
        objs.append(ll + log_prior(p, r, n_bar))
        if len(objs) > 1:
            obj = objs[-1]
            delta = obj - objs[-2]
            if delta < -FALL_TOL * abs(obj):
                if not fell:
                    fell, fall_it = True, len(objs) - 1
            elif abs(delta) <= tol * abs(obj):
                converged = True
                break
        new, n = m_step(X, lengths, seq_w, logB, logNc, post, p, r, moments)
        it += 1
        empty = n < EMPTY_FRAC * n.sum() / (N * M)
        if reseed is not None and np.any(empty):
            mu, Sigma = new.mu.copy(), new.Sigma.copy()
            for i, m in zip(*np.nonzero(empty), strict=True):
                if frozen is not None and frozen[i]:
                    continue
                mu[i, m], Sigma[i, m] = reseed(int(i), int(m))
                reseeded.add(int(i))
            new = replace(new, mu=mu, Sigma=Sigma)
        if frozen is not None and np.any(frozen):
            new = _restore(new, p, frozen)
        p = new
    if not converged:  # score the returned parameters too
        _, _, post = e_step(X, lengths, p, log_extra)
        ll = float(seq_w @ post.loglik)
        obj = ll + log_prior(p, r, n_bar)
        if objs and obj - objs[-1] < -FALL_TOL * abs(obj) and not fell:
            fell, fall_it = True, len(objs)
        lls.append(ll)
        objs.append(obj)
    release_scratch()
    log = EMLog(tuple(lls), tuple(objs), it, converged, fell, fall_it, tuple(sorted(reseeded)))
    return p, log


def log_prior(p: SpatialParams, r: np.ndarray, n_bar: float) -> float:
    """The ridge's log-prior ``-1/2 sum_im tr(Psi Sigma_im^-1)``, ``Psi = n_bar diag(r)``.

    With it the M-step ``Sigma = (scatter + Psi) / n_im`` is an exact MAP-EM step, so the
    objective ``log-likelihood + log-prior`` never decreases (the ridge is ``r`` for a
    component with the average count n_bar).
    """
    Sinv_diag = np.diagonal(np.linalg.inv(p.Sigma), axis1=-2, axis2=-1)  # (N, M, D)
    return float(-0.5 * n_bar * (Sinv_diag @ r).sum())


def _restore(new: SpatialParams, old: SpatialParams, frozen: np.ndarray) -> SpatialParams:
    """New parameters with the frozen states' rows copied back from the old ones."""
    A, c, mu, Sigma = new.A.copy(), new.c.copy(), new.mu.copy(), new.Sigma.copy()
    A[frozen], c[frozen], mu[frozen], Sigma[frozen] = (
        old.A[frozen],
        old.c[frozen],
        old.mu[frozen],
        old.Sigma[frozen],
    )
    return SpatialParams(new.pi, A, c, mu, Sigma)
