"""Gaussian (mixture) log-densities of all states at once, through Cholesky factors."""

from __future__ import annotations

import numpy as np

LOG_2PI = float(np.log(2.0 * np.pi))


def gaussian_logpdf(X: np.ndarray, mu: np.ndarray, Sigma: np.ndarray) -> np.ndarray:
    """``log N(x_t | mu_k, Sigma_k)`` for every sample and every Gaussian.

    Args:
        X: (L, D) samples.
        mu: (K, D) means.
        Sigma: (K, D, D) symmetric positive definite covariances.
    Returns:
        (L, K) log-densities.
    """
    L, D = X.shape
    K = mu.shape[0]
    C = np.linalg.cholesky(Sigma)  # (K, D, D), Sigma = C C^T
    logdet = 2.0 * np.log(np.diagonal(C, axis1=1, axis2=2)).sum(axis=1)  # (K,)
    I = np.broadcast_to(np.eye(D), C.shape)
    Ci = np.linalg.solve(C, I)  # (K, D, D) lower-triangular inverses
    # z_k = C_k^-1 (x - mu_k) = C_k^-1 x - C_k^-1 mu_k, for all k in one matmul.
    Z = X @ Ci.reshape(K * D, D).T - np.einsum("kde,ke->kd", Ci, mu).reshape(K * D)  # (L, K D)
    Z *= Z
    maha = Z @ np.kron(np.eye(K), np.ones((D, 1)))  # (L, K) sums of D squares (a matmul:
    # numpy's reduce over a short last axis is ~10x slower)
    return -0.5 * (maha + logdet + D * LOG_2PI)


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
    logN = gaussian_logpdf(X, mu.reshape(N * M, D), Sigma.reshape(N * M, D, D))
    logNc = logN.reshape(-1, N, M) + logc  # (L, N, M)
    if M == 1:
        return logNc[:, :, 0], logNc
    mx = logNc.max(axis=2)  # (L, N)
    logB = mx + np.log(np.exp(logNc - mx[..., None]) @ np.ones(M))
    return logB, logNc
