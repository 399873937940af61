"""Gaussian (mixture) log-densities of all states at once, through Cholesky factors."""

from __future__ import annotations

import numpy as np

from kinteach.hmm.scratch import scratch

LOG_2PI = float(np.log(2.0 * np.pi))


def gaussian_logpdf(X: np.ndarray, mu: np.ndarray, Sigma: np.ndarray) -> np.ndarray:
    """``log N(x_t | mu_k, Sigma_k)`` for every sample and every Gaussian.

    Args:
        X: (L, D) samples.
        mu: (K, D) means.
        Sigma: (K, D, D) symmetric positive definite covariances.
    Returns:
        (L, K) log-densities: the transpose of a C-contiguous (K, L) array (Gaussian-major,
        the layout the state sweeps of ``kinteach.hmm.inference`` read without a copy).
    """
    L, D = X.shape
    K = mu.shape[0]
    C = np.linalg.cholesky(Sigma)  # (K, D, D), Sigma = C C^T
    logdet = 2.0 * np.log(np.diagonal(C, axis1=1, axis2=2)).sum(axis=1)  # (K,)
    I = np.broadcast_to(np.eye(D), C.shape)
    Ci = np.linalg.solve(C, I)  # (K, D, D) lower-triangular inverses
    # z_k = C_k^-1 (x - mu_k) = [C_k^-1, -C_k^-1 mu_k] [x; 1], for all k in one matmul.
    Wz = np.empty((K, D, D + 1))
    Wz[:, :, :D] = Ci
    Wz[:, :, D] = -np.einsum("kde,ke->kd", Ci, mu)
    X1 = scratch("emission.X1", (D + 1, L))  # [X^T; 1] (scratch: reused by EM's next call)
    X1[:D] = X.T
    X1[D] = 1.0
    Z = np.matmul(Wz.reshape(K * D, D + 1), X1, out=scratch("emission.Z", (K * D, L)))
    Z *= Z
    Z3 = Z.reshape(K, D, L)
    maha = Z3[:, 0].copy()  # (K, L) sums of D squares, row by row (contiguous passes)
    for d in range(1, D):
        maha += Z3[:, d]
    maha += (logdet + D * LOG_2PI)[:, None]
    maha *= -0.5
    return maha.T


def mixture_logpdf(
    X: np.ndarray, c: np.ndarray, mu: np.ndarray, Sigma: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """State log-densities ``log b_i(x_t) = log sum_m c_im N(x_t | mu_im, Sigma_im)``.

    Args:
        X: (L, D) samples.
        c: (N, M) mixture weights.
        mu: (N, M, D) means.
        Sigma: (N, M, D, D) covariances.
    Returns:
        logB (L, N) and the per-component terms ``log c_im + log N_im`` (L, N, M).
    """
    N, M, D = mu.shape
    with np.errstate(divide="ignore"):
        logc = np.log(c)  # (N, M); log 0 = -inf for an unused component
    logNT = gaussian_logpdf(X, mu.reshape(N * M, D), Sigma.reshape(N * M, D, D)).T  # (N M, L)
    logNcT = logNT.reshape(N, M, -1)
    logNcT += logc[:, :, None]  # (N, M, L), state-major like gaussian_logpdf
    logNc = logNcT.transpose(2, 0, 1)  # (L, N, M) view
    if M == 1:
        return logNcT[:, 0, :].T, logNc
    mx = logNcT.max(axis=1)  # (N, L)
    mxf = np.where(np.isfinite(mx), mx, 0.0)
    logBT = mxf + np.log(np.exp(logNcT - mxf[:, None, :]).sum(axis=1))  # (N, L)
    return logBT.T, logNc
