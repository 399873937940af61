"""The motion primitive: a left-to-right HMM whose Gaussians hold time and space.

[Lee2011] Table I, [Saveriano2015] III-A. State i has M Gaussian components over
``o = [t; s]`` (time first, seconds; then the D spatial dims in their own units) with mixture
weights ``c_im``. EM only sees the spatial block (``smu``, ``ssS``); the temporal block
(``tmu``, ``ttS``, ``tsS``) comes from the Viterbi alignment (see ``kinteach.hmm.batch``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Rows of pi, A and c must sum to 1 within this (float64 round-off of a normalisation).
STOCHASTIC_TOL = 1e-8
#: How generation weighs the states over time (see ``HMM.blend``).
BLENDS = ("smooth", "eq1")
#: Relative asymmetry allowed in a covariance before it is rejected (then it is symmetrised).
SYMMETRY_TOL = 1e-9


def _frozen(name: str, value: object, ndim: int) -> np.ndarray:
    a = np.array(value, dtype=np.float64, copy=True)
    if a.ndim != ndim:
        raise ValueError(f"HMM.{name} must have {ndim} dimensions, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"HMM.{name} contains NaN or inf")
    return a


def _check_stochastic(name: str, a: np.ndarray) -> None:
    if np.any(a < 0.0):
        raise ValueError(f"HMM.{name} has negative entries (min {a.min():.3g})")
    sums = a.sum(axis=-1)
    bad = np.abs(sums - 1.0) > STOCHASTIC_TOL
    if np.any(bad):
        raise ValueError(
            f"HMM.{name} rows must sum to 1, row {int(np.argmax(bad))} sums to "
            f"{sums.flat[int(np.argmax(bad))]:.12g}"
        )


@dataclass(frozen=True, slots=True)
class HMM:
    """A left-to-right HMM with M Gaussians per state over ``[t, s]``.

    Attributes:
        initial: (N,) pi, sums to 1.
        transition: (N, N) A, ``a_ij = 0`` unless ``j in {i, i+1}``; rows sum to 1.
        weights: (N, M) mixture weights c per state; rows sum to 1.
        means: (N, M, 1+D) ``[tmu, smu]`` per component: seconds, then the dims' units.
        covariances: (N, M, 1+D, 1+D) ``[[ttS, tsS], [stS, ssS]]``, symmetric positive definite.
        dt: sample period in seconds of the data A was learned at (A counts steps of dt).
        phase_means: (N, M, 1+D) ``[tau_mu, smu]`` over the per-state time tau in [0, 1]
            ([Saveriano2015] III-A: "a normalized time variable, linearly varying from 0 to 1,
            is introduced for each state"), learned along every demo's Viterbi path; None for a
            model that has none (files written before kinteach 1.1).
        phase_covariances: (N, M, 1+D, 1+D) the matching ``[[ttS, tsS], [stS, ssS]]`` over tau.
        blend: how generation weighs the states over time: ``"smooth"`` (overlapping Gaussian
            responsibilities, ``kinteach.hmm.blend``) or ``"eq1"`` ([Lee2011] eq. 1 as printed:
            forward-backward on the temporal sequence, sharp switches).

    Invalid values raise ``ValueError`` naming the field. Arrays are stored as read-only
    float64 copies, so a model can be shared freely.
    """

    initial: np.ndarray
    transition: np.ndarray
    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    dt: float
    phase_means: np.ndarray | None = None
    phase_covariances: np.ndarray | None = None
    blend: str = "smooth"

    def __post_init__(self) -> None:
        pi = _frozen("initial", self.initial, 1)
        A = _frozen("transition", self.transition, 2)
        c = _frozen("weights", self.weights, 2)
        mu = _frozen("means", self.means, 3)
        Sigma = _frozen("covariances", self.covariances, 4)
        N = pi.shape[0]
        if N < 1:
            raise ValueError("HMM.initial must have at least one state")
        if A.shape != (N, N):
            raise ValueError(f"HMM.transition must be ({N}, {N}), got {A.shape}")
        if c.shape[0] != N or c.shape[1] < 1:
            raise ValueError(f"HMM.weights must be ({N}, M>=1), got {c.shape}")
        M = c.shape[1]
        if mu.shape[:2] != (N, M) or mu.shape[2] < 2:
            raise ValueError(f"HMM.means must be ({N}, {M}, 1+D) with D >= 1, got {mu.shape}")
        d = mu.shape[2]
        if Sigma.shape != (N, M, d, d):
            raise ValueError(f"HMM.covariances must be ({N}, {M}, {d}, {d}), got {Sigma.shape}")
        _check_stochastic("initial", pi)
        _check_stochastic("transition", A)
        _check_stochastic("weights", c)
        band = np.eye(N, dtype=bool) | np.eye(N, k=1, dtype=bool)
        if np.any(A[~band] != 0.0):
            i, j = np.argwhere((A != 0.0) & ~band)[0]
            raise ValueError(
                f"HMM.transition must be left-to-right (a_ij = 0 unless j in {{i, i+1}}), "
                f"a[{i},{j}] = {A[i, j]:.3g}"
            )
        asym = np.abs(Sigma - np.swapaxes(Sigma, -1, -2))
        scale = np.maximum(np.abs(Sigma).max(axis=(-1, -2), keepdims=True), 1e-300)
        if np.any(asym > SYMMETRY_TOL * scale):
            raise ValueError("HMM.covariances must be symmetric")
        Sigma = 0.5 * (Sigma + np.swapaxes(Sigma, -1, -2))
        try:
            np.linalg.cholesky(Sigma)
        except np.linalg.LinAlgError:
            raise ValueError("HMM.covariances must be positive definite") from None
        dt = float(self.dt)
        if not np.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"HMM.dt must be a positive number of seconds, got {self.dt!r}")
        for name, a in (
            ("initial", pi),
            ("transition", A),
            ("weights", c),
            ("means", mu),
            ("covariances", Sigma),
        ):
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "dt", dt)
        if self.blend not in BLENDS:
            raise ValueError(f"HMM.blend must be one of {BLENDS}, got {self.blend!r}")
        if (self.phase_means is None) != (self.phase_covariances is None):
            raise ValueError("HMM.phase_means and HMM.phase_covariances go together")
        if self.phase_means is not None:
            pmu = _frozen("phase_means", self.phase_means, 3)
            pS = _frozen("phase_covariances", self.phase_covariances, 4)
            if pmu.shape != mu.shape or pS.shape != Sigma.shape:
                raise ValueError(
                    f"HMM.phase_means/phase_covariances must be shaped like means/covariances "
                    f"{mu.shape}/{Sigma.shape}, got {pmu.shape}/{pS.shape}"
                )
            pS = 0.5 * (pS + np.swapaxes(pS, -1, -2))
            try:
                np.linalg.cholesky(pS)
            except np.linalg.LinAlgError:
                raise ValueError("HMM.phase_covariances must be positive definite") from None
            for name, a in (("phase_means", pmu), ("phase_covariances", pS)):
                a.setflags(write=False)
                object.__setattr__(self, name, a)

    @property
    def n_states(self) -> int:
        """N, the number of states."""
        return int(self.initial.shape[0])

    @property
    def n_gaussians(self) -> int:
        """M, the number of Gaussian components per state."""
        return int(self.weights.shape[1])

    @property
    def n_dims(self) -> int:
        """D, the number of spatial dims (the Gaussians are over 1 + D values)."""
        return int(self.means.shape[2] - 1)

    def state_gaussians(self) -> tuple[np.ndarray, np.ndarray]:
        """Each state's mixture moment-matched to one Gaussian over ``[t, s]``.

        ``mu_i = sum_m c_im mu_im``, ``Sigma_i = sum_m c_im (Sigma_im + d d^T)``,
        ``d = mu_im - mu_i``. Returns means (N, 1+D) and covariances (N, 1+D, 1+D).
        """
        c = self.weights  # (N, M)
        mu = np.einsum("nm,nmd->nd", c, self.means)  # (N, 1+D)
        d = self.means - mu[:, None, :]  # (N, M, 1+D)
        Sigma = np.einsum("nm,nmde->nde", c, self.covariances + d[..., :, None] * d[..., None, :])
        return mu, 0.5 * (Sigma + np.swapaxes(Sigma, -1, -2))

    # Views used by the algorithms (no copies of the model's meaning, only slices).
    def spatial(self) -> tuple[np.ndarray, np.ndarray]:
        """``smu`` (N, M, D) and ``ssS`` (N, M, D, D), the blocks EM works on."""
        return self.means[..., 1:], self.covariances[..., 1:, 1:]

    def temporal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``tmu`` (N, M) in s, ``ttS`` (N, M) in s^2 and ``tsS`` (N, M, D) in s x units."""
        return self.means[..., 0], self.covariances[..., 0, 0], self.covariances[..., 0, 1:]
