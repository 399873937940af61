"""Tests of kinteach.control.prioritized (recursive prioritized IK, damped inverse, projectors)."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.prioritized import (
    DEFAULT_DAMPING,
    CholeskyMemo,
    TaskTerm,
    cholesky_step,
    damped_gain_bound,
    damped_gains,
    nullspace_projector,
    prioritized_step,
    prioritized_velocity,
    svd_step,
)

EXACT = 1e-9  # solves of well-conditioned 6x7 systems: rounding ~1e-14, generous margin
N_CASES = 200


def _well_conditioned(rng: np.random.Generator, m: int, nv: int) -> np.ndarray:
    """A random (m, nv) matrix whose singular values lie in [0.5, 2] (far above eps)."""
    U, _ = np.linalg.qr(rng.normal(size=(m, m)))
    V, _ = np.linalg.qr(rng.normal(size=(nv, nv)))
    s = rng.uniform(0.5, 2.0, size=min(m, nv))
    S = np.zeros((m, nv))
    S[: s.size, : s.size] = np.diag(s)
    return U @ S @ V.T


def test_single_full_rank_task_is_solved_exactly() -> None:
    """One well-conditioned task: J qdot = xdot and qdot is the minimum-norm solution."""
    rng = np.random.default_rng(0)
    for _ in range(N_CASES):
        J = _well_conditioned(rng, 6, 7)
        xdot = rng.normal(size=6)
        qdot = prioritized_velocity([TaskTerm(J, xdot)], 7)
        np.testing.assert_allclose(J @ qdot, xdot, atol=EXACT)
        np.testing.assert_allclose(qdot, np.linalg.pinv(J) @ xdot, atol=EXACT)


def test_lower_priority_never_changes_higher_task_velocity() -> None:
    """Adding task 2 leaves J1 qdot equal to the task-1-only solution (strict priority)."""
    rng = np.random.default_rng(1)
    for _ in range(N_CASES):
        J1 = _well_conditioned(rng, int(rng.integers(1, 7)), 7)
        J2 = rng.normal(size=(int(rng.integers(1, 7)), 7))
        t1 = TaskTerm(J1, rng.normal(size=J1.shape[0]))
        t2 = TaskTerm(J2, 10.0 * rng.normal(size=J2.shape[0]))
        alone = J1 @ prioritized_velocity([t1], 7)
        both = J1 @ prioritized_velocity([t1, t2], 7)
        np.testing.assert_allclose(both, alone, atol=EXACT)


def test_three_tasks_keep_both_higher_velocities() -> None:
    """With three tasks, the third changes neither the first's nor the second's velocity."""
    rng = np.random.default_rng(2)
    for _ in range(N_CASES):
        J1, J2 = _well_conditioned(rng, 3, 9), _well_conditioned(rng, 3, 9)
        J3 = rng.normal(size=(3, 9))
        t = [TaskTerm(J, rng.normal(size=3)) for J in (J1, J2, J3)]
        q2 = prioritized_velocity(t[:2], 9)
        q3 = prioritized_velocity(t, 9)
        np.testing.assert_allclose(J1 @ q3, J1 @ q2, atol=EXACT)
        np.testing.assert_allclose(J2 @ q3, J2 @ q2, atol=EXACT)


def test_compatible_tasks_are_both_met() -> None:
    """A 3-D and a 3-D task on 7 joints (jointly full rank): both velocities are achieved."""
    rng = np.random.default_rng(3)
    for _ in range(N_CASES):
        J = _well_conditioned(rng, 6, 7)  # stacked tasks jointly well-conditioned
        # ...but the projected J2 N1 can still be damped if it is near-singular; require margin
        J1, J2 = J[:3], J[3:]
        N1 = nullspace_projector(J1)
        if np.linalg.svd(J2 @ N1, compute_uv=False).min() < 2.0 * DEFAULT_DAMPING:
            continue
        x1, x2 = rng.normal(size=3), rng.normal(size=3)
        qdot = prioritized_velocity([TaskTerm(J1, x1), TaskTerm(J2, x2)], 7)
        np.testing.assert_allclose(J1 @ qdot, x1, atol=EXACT)
        np.testing.assert_allclose(J2 @ qdot, x2, atol=EXACT)


def test_velocity_bounded_near_singularities() -> None:
    """Nearly singular J (sigma_min down to 1e-12): ||qdot|| <= ||xdot|| / (sqrt(2) lambda)."""
    rng = np.random.default_rng(4)
    bound_gain = damped_gain_bound(DEFAULT_DAMPING)
    for k in range(N_CASES):
        U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
        V, _ = np.linalg.qr(rng.normal(size=(7, 7)))
        s = np.sort(rng.uniform(0.1, 2.0, size=6))[::-1]
        s[-1] = 10.0 ** -rng.uniform(1, 12) if k % 2 else rng.uniform(0, 3 * DEFAULT_DAMPING)
        J = U @ np.diag(s) @ V[:6]
        xdot = rng.normal(size=6)
        qdot = prioritized_velocity([TaskTerm(J, xdot)], 7)
        assert np.linalg.norm(qdot) <= bound_gain * np.linalg.norm(xdot) * (1 + 1e-12)


def test_damped_gain_is_continuous_and_bounded() -> None:
    """The gain sigma/(sigma^2 + lambda(sigma)^2) is exact above eps, <= 1/eps, continuous."""
    lam = 0.05
    eps = np.sqrt(2.0) * lam
    s = np.concatenate([np.geomspace(10.0, 1e-8, 4000), [eps, eps * (1 - 1e-12)]])
    s = np.sort(s)[::-1]
    g, rank = damped_gains(s, lam, 1e-12)
    assert rank == s.size
    assert g.max() <= 1.0 / eps * (1 + 1e-12)
    above = s >= eps
    np.testing.assert_allclose(g[above], 1.0 / s[above], rtol=1e-12)
    assert np.max(np.abs(np.diff(g))) < 0.05 / eps  # no jump on a fine grid


def test_projector_is_an_exact_orthogonal_projector() -> None:
    """N = I - pinv(J) J is symmetric, idempotent and annihilates J (rank-deficient J too)."""
    rng = np.random.default_rng(5)
    J = rng.normal(size=(4, 2)) @ rng.normal(size=(2, 7))  # rank 2
    N = nullspace_projector(J)
    np.testing.assert_allclose(N, N.T, atol=1e-12)
    np.testing.assert_allclose(N @ N, N, atol=1e-12)
    np.testing.assert_allclose(J @ N, 0.0, atol=1e-12)
    assert np.trace(N) == pytest.approx(5.0, abs=1e-9)


def test_structurally_redundant_task_is_ignored() -> None:
    """A second task identical to the first adds nothing and produces no NaN."""
    J = np.eye(3, 7)
    x = np.array([0.1, -0.2, 0.3])
    qdot = prioritized_velocity([TaskTerm(J, x), TaskTerm(J, -x)], 7)
    np.testing.assert_allclose(J @ qdot, x, atol=EXACT)
    assert np.all(np.isfinite(qdot))


# -- fast paths of prioritized_step against the plain SVD formula --------------------------------

SAME = 1e-9  # relative: fast path vs SVD, rounding ~1e-13 at sigma_min >= 0.028; margin


def _svd_formula(J, xdot, qdot, N, nv, lam=DEFAULT_DAMPING, rank_tol=1e-9):
    """The module docstring's recursion written with np.linalg.svd, independent of the code."""
    Nk = np.eye(nv) if N is None else N
    q = np.zeros(nv) if qdot is None else qdot
    Jbar = J @ Nk
    U, s, Vt = np.linalg.svd(Jbar, full_matrices=False)
    tol = rank_tol * max(1.0, s[0]) if s.size else 0.0
    keep = s > tol
    lam2 = np.maximum(lam**2 * (1.0 - s**2 / (2.0 * lam**2)), 0.0)
    g = np.where(keep, s / (s**2 + lam2 + ~keep), 0.0)
    dq = Vt.T @ (g * (U.T @ (xdot - J @ q)))
    P = Vt[keep].T @ Vt[keep]
    return q + dq, Nk - P


def _random_case(rng: np.random.Generator, k: int, m: int, nv: int):
    """(J (m, nv), xdot, qdot, N): a previous task's projector, J's singular values well
    conditioned, near eps, below eps, or exactly rank-deficient (cycling with k)."""
    U, _ = np.linalg.qr(rng.normal(size=(m, m)))
    V, _ = np.linalg.qr(rng.normal(size=(nv, nv)))
    s = rng.uniform(0.3, 3.0, size=m)
    kind = k % 5
    if kind == 1:
        s[-1] = rng.uniform(0.5, 2.0) * np.sqrt(2.0) * DEFAULT_DAMPING  # around eps
    elif kind == 2:
        s[-1] = 10.0 ** -rng.uniform(2, 12)  # damped or below the rank tolerance
    elif kind == 3:
        s[-1] = 0.0  # rank-deficient
    J = U @ np.diag(s) @ V[:m] * 10.0 ** rng.uniform(-1, 1)
    qdot, N = None, None
    if k % 2:  # below a previous task of 1..3 rows
        J0 = rng.normal(size=(int(rng.integers(1, 4)), nv))
        qdot, N = _svd_formula(J0, rng.normal(size=J0.shape[0]), None, None, nv)
    return J, rng.normal(size=m), qdot, N


@pytest.mark.parametrize("m", [1, 2, 3, 6])
def test_fast_paths_equal_the_svd_formula(m: int) -> None:
    """prioritized_step (one-row and Cholesky fast paths) and svd_step both equal the damped
    SVD recursion written with np.linalg.svd: well-conditioned, near-eps, damped and
    rank-deficient Jacobians, with and without a higher task's projector."""
    rng = np.random.default_rng(10 + m)
    nv = 7
    for k in range(N_CASES):
        J, xdot, qdot, N = _random_case(rng, k, m, nv)
        q_ref, N_ref = _svd_formula(J, xdot, qdot, N, nv)
        for step in (prioritized_step, svd_step):
            q, Nk = step(TaskTerm(J, xdot), qdot, N, nv, project=True)
            q = np.zeros(nv) if q is None else q
            Nk = np.eye(nv) if Nk is None else Nk
            scale = max(1.0, float(np.abs(q_ref).max()))
            np.testing.assert_allclose(q, q_ref, rtol=0, atol=SAME * scale)
            np.testing.assert_allclose(Nk, N_ref, rtol=0, atol=SAME)


def test_cholesky_path_declines_what_it_cannot_certify() -> None:
    """cholesky_step returns None for sigma_min < eps, rank deficiency and NaN, and the SVD's
    result for a well-conditioned Jbar."""
    rng = np.random.default_rng(20)
    U, _, Vt = np.linalg.svd(rng.normal(size=(6, 7)), full_matrices=False)
    r = rng.normal(size=6)
    for s_min in (0.02, 1e-6, 0.0):  # eps = 0.028
        J = U @ np.diag([1.0, 1.0, 1.0, 1.0, 1.0, s_min]) @ Vt
        assert cholesky_step(J, r, None, None, 7) is None
    J = U @ np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 0.5]) @ Vt
    assert cholesky_step(np.full((6, 7), np.nan), r, None, None, 7) is None
    q, N = cholesky_step(J, r, None, None, 7)
    q_ref, N_ref = _svd_formula(J, r, None, None, 7)
    np.testing.assert_allclose(q, q_ref, atol=SAME)
    np.testing.assert_allclose(N, N_ref, atol=SAME)


def test_zero_and_tiny_rows_add_nothing() -> None:
    """A one-row task with a zero (or below-tolerance) projected row leaves qdot and N as they
    were, like the SVD's rank 0."""
    N = nullspace_projector(np.eye(6, 7))
    qdot = np.arange(7.0)
    for row in (np.zeros((1, 7)), 1e-13 * np.eye(1, 7)):
        q, Nk = prioritized_step(TaskTerm(row, np.ones(1)), qdot, N, 7)
        assert q is qdot and Nk is N


def test_nan_task_still_raises() -> None:
    """A NaN Jacobian is not hidden by a fast path: the SVD path refuses it, as before."""
    with pytest.raises(np.linalg.LinAlgError):
        prioritized_step(TaskTerm(np.full((1, 7), np.nan), np.ones(1)), None, None, 7)
    with pytest.raises(np.linalg.LinAlgError):
        prioritized_step(TaskTerm(np.full((6, 7), np.nan), np.ones(6)), None, None, 7)


def test_cholesky_memo_changes_only_the_path() -> None:
    """With a CholeskyMemo, a level where the Cholesky path declined goes to the SVD for
    ``retry`` calls and then tries again; every result equals the memo-less one."""
    rng = np.random.default_rng(30)
    memo = CholeskyMemo(retry=3)
    U, _, Vt = np.linalg.svd(rng.normal(size=(6, 7)), full_matrices=False)
    singular = U @ np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 0.0]) @ Vt  # Cholesky declines
    for k in range(20):
        J = singular if k < 10 else _well_conditioned(rng, 6, 7)
        term = TaskTerm(J, rng.normal(size=6))
        q_ref, N_ref = prioritized_step(term, None, None, 7)
        q, N = prioritized_step(term, None, None, 7, memo=memo, key="T_ee")
        np.testing.assert_allclose(q, q_ref, rtol=0, atol=SAME)
        np.testing.assert_allclose(N, N_ref, rtol=0, atol=SAME)
        assert memo.try_now("other")  # keys are independent
    assert memo.try_now("T_ee")  # after the singular phase the Cholesky was retried and taken
