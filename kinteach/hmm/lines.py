"""A state's Gaussian as a regression line in time: fit it, and write it as a Gaussian.

Eq. 2 of [Lee2011] reads a state's Gaussian over ``[t, s]`` as the line
``s = smu + stS ttS^-1 (t - tmu)`` with the conditional covariance ``ssS - stS ttS^-1 tsS``
(eq. 3). Where kinteach sets a state's extent in time itself (learning on an aligned axis,
refining on the primitive's clock), it fits the line by weighted least squares and writes the
Gaussian whose regression is that line: ``tsS = beta ttS`` and ``ssS = C + beta beta^T ttS``.
"""

from __future__ import annotations

import numpy as np


def line_fit(
    x: np.ndarray, S: np.ndarray, w: np.ndarray, x_at: float, ridge: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weighted least-squares line ``s = y + beta (t - x_at)``: beta (D,), y (D,) and the
    weighted residual covariance (D, D) plus the ridge."""
    W = w.sum()
    xm = w @ x / W
    Sm = w @ S / W  # (D,)
    d = x - xm
    beta = (w * d) @ (S - Sm) / max(float(w @ d**2), 1e-300)  # (D,)
    R = S - Sm - np.outer(d, beta)  # (n, D)
    return beta, Sm + beta * (x_at - xm), (R * w[:, None]).T @ R / W + np.diag(ridge)


def keep_block(C_new: np.ndarray, C_old: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """C_new (D, D) with the kept dims' block from C_old, the cross terms between kept and
    refit dims halved until the matrix is positive definite."""
    C = np.array(C_new)
    kk, ku = np.ix_(keep, keep), np.ix_(keep, ~keep)
    C[kk] = C_old[kk]
    for _ in range(60):
        try:
            np.linalg.cholesky(C)
            return C
        except np.linalg.LinAlgError:
            C[ku] *= 0.5
            C[np.ix_(~keep, keep)] *= 0.5
    C[ku] = 0.0
    C[np.ix_(~keep, keep)] = 0.0
    return C


def line_gaussian(
    tmu: float, ttS: float, y_mid: np.ndarray, beta: np.ndarray, C_res: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The Gaussian over ``[t, s]`` with temporal mean tmu and variance ttS whose regression
    (eq. 2) is the line through ``y_mid`` at tmu with slope ``beta`` (D,), and whose conditional
    covariance (eq. 3) is ``C_res`` (D, D): ``tsS = beta ttS``,
    ``ssS = C_res + beta beta^T ttS``."""
    D = len(y_mid)
    C = np.empty((1 + D, 1 + D))
    C[0, 0] = ttS
    C[0, 1:] = C[1:, 0] = beta * ttS
    C[1:, 1:] = C_res + np.outer(beta, beta) * ttS
    return np.r_[tmu, y_mid], C


def anchored_fit(
    x: np.ndarray, S: np.ndarray, w: np.ndarray, x0: float, y0: np.ndarray, ridge: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Slope beta (D,) of the weighted least-squares line through ``(x0, y0)``,
    ``s = y0 + beta (t - x0)``, and its weighted residual covariance (D, D) plus the ridge."""
    d = x - x0  # (n,)
    beta = (w * d) @ (S - y0) / max(float(w @ d**2), 1e-300)  # (D,)
    R = S - y0 - np.outer(d, beta)  # (n, D)
    return beta, (R * w[:, None]).T @ R / w.sum() + np.diag(ridge)


def blended_lines(
    t: np.ndarray, S: np.ndarray, w: np.ndarray, zeta: np.ndarray, tmu: np.ndarray, ridge
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The N lines whose blend fits the samples best: weighted least squares of
    ``s(t) = sum_i zeta_i(t) (y_i + beta_i (t - tmu_i))`` on all samples at once.

    Fitting each state's line on its own segment ignores that the output near a border is a
    blend of two lines extrapolated past their segments; fitting them through the blend makes
    the generated mean the least-squares fit of the demonstrations for the given weights.

    Args:
        t: (n,) times [s]. S: (n, D) samples. w: (n,) sample weights.
        zeta: (n, N) the blend's weights at the samples. tmu: (N,) each line's reference time.
        ridge: (D,) spatial ridge.
    Returns:
        y (N, D), beta (N, D) and each state's residual covariance (N, D, D), the residuals
        weighted by ``w zeta_i``, plus the ridge.
    """
    n, N = zeta.shape
    Phi = np.concatenate([zeta, zeta * (t[:, None] - tmu[None])], axis=1)  # (n, 2N)
    G = (Phi * w[:, None]).T @ Phi  # (2N, 2N)
    G[np.diag_indices_from(G)] += 1e-10 * max(float(np.trace(G)) / (2 * N), 1e-300)
    coef = np.linalg.solve(G, (Phi * w[:, None]).T @ S)  # (2N, D)
    R = S - Phi @ coef  # (n, D)
    wz = w[:, None] * zeta  # (n, N)
    C = np.einsum("ni,nd,ne->ide", wz, R, R) / np.maximum(wz.sum(axis=0), 1e-300)[:, None, None]
    C += np.diag(np.asarray(ridge, dtype=float))[None]
    return coef[:N], coef[N:], C
