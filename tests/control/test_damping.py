"""Tests of kinteach.control.damping (double diagonalization, [AlbuSchaeffer2003])."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.damping import CachedDamping, double_diagonalization_damping
from kinteach.errors import InputError

RATIO = 1e-9  # modal damping ratio from closed-loop eigenvalues (eig of a 6x6 companion)


def _spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T + 0.5 * np.eye(n))


def _closed_loop_ratios(M: np.ndarray, D: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Damping ratios -Re(mu)/|mu| of the eigenvalues of M xdd + D xd + K x = 0."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ D]])
    mu = np.linalg.eigvals(A)
    return -mu.real / np.abs(mu)


@pytest.mark.parametrize("zeta", [0.7, 1.0 - 1e-6, 0.3])
@pytest.mark.parametrize("n", [2, 3])
def test_every_mode_has_the_requested_damping_ratio(zeta: float, n: int) -> None:
    """M xdd + D xd + K x = 0 has eigenvalues with damping ratio zeta in every mode."""
    rng = np.random.default_rng(n)
    for _ in range(20):
        M, K = _spd(rng, n, 0.5), _spd(rng, n, 300.0)
        D = double_diagonalization_damping(M, K, zeta=zeta, omega_floor=0.0)
        np.testing.assert_allclose(_closed_loop_ratios(M, D, K), zeta, atol=RATIO)


def test_damping_is_symmetric_psd() -> None:
    """D = D^T with nonnegative eigenvalues, also for a rank-deficient K."""
    rng = np.random.default_rng(9)
    M = _spd(rng, 5, 1.0)
    B = rng.normal(size=(5, 2))
    K = 100.0 * B @ B.T  # rank 2
    for floor in (0.0, 5.0):
        D = double_diagonalization_damping(M, K, omega_floor=floor)
        np.testing.assert_allclose(D, D.T, atol=1e-12)
        assert np.linalg.eigvalsh(D).min() >= -1e-10


def test_floor_damps_the_soft_modes() -> None:
    """K = 0 (saturated tube): D = 2 zeta omega_floor M, not 0; stiff modes keep ratio zeta."""
    rng = np.random.default_rng(10)
    M = _spd(rng, 3, 1.0)
    D = double_diagonalization_damping(M, np.zeros((3, 3)), zeta=0.7, omega_floor=5.0)
    np.testing.assert_allclose(D, 2 * 0.7 * 5.0 * M, rtol=1e-10)
    K = _spd(rng, 3, 1e4)  # all modal frequencies far above 5 rad/s
    D = double_diagonalization_damping(M, K, omega_floor=5.0)
    np.testing.assert_allclose(_closed_loop_ratios(M, D, K), 0.7, atol=RATIO)


def test_cached_damping_recomputes_every_n_calls() -> None:
    """CachedDamping returns the same D for N calls, then the new one."""
    rng = np.random.default_rng(11)
    M, K1, K2 = _spd(rng, 3, 1.0), _spd(rng, 3, 100.0), _spd(rng, 3, 400.0)
    cache = CachedDamping(update_every=3)
    D1 = cache(M, K1)
    assert cache(M, K2) is D1 and cache(M, K2) is D1
    np.testing.assert_allclose(cache(M, K2), double_diagonalization_damping(M, K2))
    with pytest.raises(InputError):
        CachedDamping(update_every=0)


def test_lapack_path_equals_the_eigh_formula() -> None:
    """D from the direct LAPACK dsygvd call equals the documented formula computed with
    scipy.linalg.eigh, ``(M Q) diag(2 zeta max(omega, floor)) (M Q)^T``, on random SPD M and
    PSD K (rank-deficient too) of the justin19 size; a non-SPD M raises LinAlgError."""
    from scipy.linalg import eigh

    rng = np.random.default_rng(21)
    for rank in (17, 9, 0):
        M = _spd(rng, 17, 0.3)
        B = rng.normal(size=(17, rank))
        K = 200.0 * B @ B.T
        lam, Q = eigh(K, M)
        omega = np.maximum(np.sqrt(np.maximum(lam, 0.0)), 5.0)
        ref = (M @ Q) @ np.diag(2.0 * 0.7 * omega) @ (M @ Q).T
        D = double_diagonalization_damping(M, K, zeta=0.7, omega_floor=5.0)
        assert np.abs(D - ref).max() <= 1e-12 * np.abs(ref).max()
    with pytest.raises(np.linalg.LinAlgError):
        double_diagonalization_damping(-np.eye(3), np.eye(3))
