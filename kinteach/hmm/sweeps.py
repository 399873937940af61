"""Forward and backward passes of a left-to-right HMM as one bidiagonal solve per state.

For a left-to-right A the forward recursion of state j is a first-order recurrence in time
whose input is state j-1, so the whole forward pass is N bidiagonal solves (one per state, in
order; BLAS's banded triangular solve ``dtbsv`` runs each as one C loop over all L samples),
the backward pass N more in reverse order. It is exact (the same products and sums as the
step-by-step recursion) and costs ~2N C loops instead of ~L numpy steps, but it does not
renormalise at every step: ``inference`` uses it where every sequence's scaled likelihood stays
above ``SWEEP_FLOOR`` (demos up to ~10^4 samples), else the blocks of ``recursions`` take over.

BLAS is reached through scipy's public wrappers (``scipy.linalg.blas.dtbsv``), imported on the
first sweep: importing ``kinteach.hmm`` does not import scipy.linalg (see
``benchmarks/hmm_vs_hmmlearn.py`` for the cost per EM iteration).
"""

from __future__ import annotations

import numpy as np

#: ``state_sweeps`` is trusted where every sequence's scaled likelihood
#: ``P = sum_j alpha_T(j) = sum_j alpha_t(j) beta_t(j)`` (<= 1, the same at every t) is above
#: this: then every state with a posterior above 1e-12 has alpha and beta above 1e-212 (both
#: are <= 1), far from float64's subnormals, and the terms lost to underflow (< 1e-308) are
#: below 1e-96 of them.
SWEEP_FLOOR = 1e-200


def transition_weights(
    BsT: np.ndarray,
    A: np.ndarray,
    starts: np.ndarray,
    out: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The two transition terms of every step t -> t+1 on the concatenated axis.

    Args:
        BsT: (N, L) scaled emissions ``b_j(o_t)``, state-major.
        A: (N, N) left-to-right transition matrix; starts: (E,) first sample of each sequence.
        out: arrays of the returned shapes to write into.
    Returns:
        nPd (N, L-1) ``-a_jj b_j(o_{t+1})`` (negated: the off-diagonal of the systems in
        ``state_sweeps``) and Po (N-1, L-1) ``a_j,j+1 b_{j+1}(o_{t+1})``, both 0 at the steps
        that cross into a new sequence (t + 1 in starts).
    """
    cut = starts[1:] - 1  # (E-1,) the step t -> t+1 = start of the next sequence
    nPd, Po = out if out is not None else (None, None)
    nPd = np.multiply(BsT[:, 1:], -np.diagonal(A)[:, None], out=nPd)  # (N, L-1)
    Po = np.multiply(BsT[1:, 1:], np.diagonal(A, 1)[:, None], out=Po)  # (N-1, L-1)
    nPd[:, cut] = 0.0
    Po[:, cut] = 0.0
    return nPd, Po


def state_sweeps(
    BsT: np.ndarray,
    nPd: np.ndarray,
    Po: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    pi: np.ndarray,
    out: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Unnormalised alpha and beta (N, L) by one bidiagonal solve per state and direction.

    With ``Pd = -nPd``, forward ([Rabiner1989] eq. 20 with a bidiagonal A), for every state
    j in order: ``alpha_{t+1}(j) = Pd_t(j) alpha_t(j) + Po_t(j-1) alpha_t(j-1)`` and at each
    sequence's first sample ``alpha_s(j) = pi_j b_j(o_s)`` (Pd, Po are 0 across sequences):
    the unit lower-bidiagonal system ``(I - diag(Pd(j), -1)) alpha(j) = rhs``, solved by
    forward substitution in one C loop. Backward (eq. 25), for j in reverse order:
    ``beta_t(j) = Pd_t(j) beta_{t+1}(j) + Po_t(j) beta_{t+1}(j+1)``, ``beta = 1`` at each
    sequence's last sample: the transposed system.

    The emissions are scaled per sample (max 1), so alpha and beta are <= 1 and the check
    against ``SWEEP_FLOOR`` is done by the caller on ``sum_j alpha_t(j) beta_t(j)``.
    Returns (alpha, beta), both (N, L) C-contiguous (``out``, when given, is written).
    """
    N, L = BsT.shape
    solve = BandSolver(nPd)
    alpha, beta = out if out is not None else (np.empty((N, L)), np.empty((N, L)))
    for j in range(N):
        a = alpha[j]
        if j == 0:
            a.fill(0.0)
        else:
            a[0] = 0.0
            np.multiply(alpha[j - 1, :-1], Po[j - 1], out=a[1:])
        a[starts] = pi[j] * BsT[j, starts]
        solve(j, a, forward=True)
    for j in range(N - 1, -1, -1):
        b = beta[j]
        if j == N - 1:
            b.fill(0.0)
        else:
            b[-1] = 0.0
            np.multiply(beta[j + 1, 1:], Po[j], out=b[:-1])
        b[ends] = 1.0
        solve(j, b, forward=False)
    return alpha, beta


class BandSolver:
    """``x_{t+1} = b_{t+1} - e_t x_t`` (forward) or ``x_t = b_t - e_t x_{t+1}`` (backward) in
    place, with ``e = nPd[j]`` of state j: the unit lower-bidiagonal band (sub-diagonal e)
    solved as ``A x = b`` or ``A^T x = b`` by BLAS ``dtbsv`` in one pass. The bands of all
    states are laid out once per sweep."""

    def __init__(self, nPd: np.ndarray) -> None:
        """nPd: (N, L-1) the sub-diagonals, one row per state."""
        # imported on first use (scipy.linalg is slow); scipy builds its BLAS wrappers at import,
        # so the type checker cannot see them
        from scipy.linalg.blas import dtbsv  # pyright: ignore[reportAttributeAccessIssue]

        N, Lm1 = nPd.shape
        band = np.empty((N, Lm1 + 1, 2))  # state j: the (2, L) band in column-major order
        band[:, :, 0] = 1.0  # the unit diagonal (not read with diag=1)
        band[:, :-1, 1] = nPd
        band[:, -1, 1] = 0.0
        self._bands = band.transpose(0, 2, 1)  # (N, 2, L): each [j] Fortran-contiguous
        self._dtbsv = dtbsv

    def __call__(self, j: int, x: np.ndarray, *, forward: bool) -> None:
        """Solve state j's recurrence in place; x (L,) contiguous float64."""
        y = self._dtbsv(
            1, self._bands[j], x, lower=1, trans=0 if forward else 1, diag=1, overwrite_x=1
        )
        if y is not x:  # the wrapper copied (x not contiguous float64)
            x[:] = y
