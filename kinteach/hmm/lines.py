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
