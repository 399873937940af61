"""Prioritized inverse kinematics by successive null-space projection.

Recursive form ([Siciliano1991], used by [Saveriano2015] Sec. IV-A for each task definition)::

    qdot_0 = 0,  N_0 = I
    Jbar_k = J_k N_{k-1}                                    # (m_k, nv)
    qdot_k = qdot_{k-1} + Jbar_k^# (xdot_k - J_k qdot_{k-1})
    N_k    = N_{k-1} - pinv(Jbar_k) Jbar_k                  # exact orthogonal projector

``Jbar_k^#`` is a damped least-squares inverse with *selective* damping: from the SVD
``Jbar_k = U diag(sigma) V^T`` each singular direction is inverted with the gain
``sigma / (sigma^2 + lambda(sigma)^2)``, ``lambda(sigma)^2 = lambda^2 (1 - sigma^2 / eps^2)`` for
``sigma < eps = sqrt(2) lambda`` and 0 above. So

- directions with ``sigma >= eps`` are inverted exactly (a well-conditioned task is met exactly);
- the gain is continuous in ``sigma`` and never exceeds ``1 / eps = 1 / (sqrt(2) lambda)`` (it
  rises monotonically to that value at ``sigma = eps`` and falls as ``1 / sigma`` above), so
  ``||qdot_k - qdot_{k-1}|| <= ||xdot_k - J_k qdot_{k-1}|| / (sqrt(2) lambda)``: bounded
  through singularities (:func:`damped_gain_bound`).

Singular values below the rank tolerance ``rank_tol * max(1, sigma_max)`` count as zero both in
the inverse and in the projector. Because every inverse direction ``V`` lies in the range of
``N_{k-1}`` and ``J_i N_{k-1} = 0`` for higher-priority tasks ``i < k`` (exactly, when those
tasks are not rank-deficient), lower-priority tasks never change the velocity of a higher one.

Cost: one LAPACK ``dgesdd`` and a few small products per task; a one-row task and a
well-conditioned one take cheaper, equivalent paths (:func:`prioritized_step`; the timings are
in docs/house.md).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from typing import NamedTuple

import numpy as np
from scipy.linalg import get_lapack_funcs

DEFAULT_DAMPING = 0.02
"""``lambda`` of the damped inverse, in the task's units (m/rad per unit of qdot): with
``eps = sqrt(2) lambda ~ 0.028`` only directions within ~3 % of a unit-Jacobian's scale are damped;
the inverse gain is at most ``1 / eps ~ 35``."""

DEFAULT_RANK_TOL = 1e-9
"""Singular values below ``rank_tol * max(1, sigma_max)`` are treated as exact zeros."""

# scipy.linalg.lapack.dgesdd, dpotrf, dtrtri (the module's names come from a compiled star import
# the type checker cannot see)
_gesdd, _potrf, _trtri = get_lapack_funcs(("gesdd", "potrf", "trtri"), dtype=np.float64)


class TaskTerm(NamedTuple):
    """One task at the velocity level: ``J qdot = xdot`` is wanted ([Saveriano2015] IV-A).

    Attributes:
        J: (m, nv) task Jacobian.
        xdot: (m,) desired task velocity (units of the task: m/s, rad/s).
    """

    J: np.ndarray
    xdot: np.ndarray


class CholeskyMemo:
    """Where :func:`cholesky_step` declined: such a level skips it for ``retry`` calls.

    A level that stays rank-deficient (``[T_ic, T_ee]`` with ``T_ic`` inside ``T_ee``'s span:
    a push on the end effector) or near-singular would otherwise pay the Cholesky before
    every SVD. Only the cost depends on it: the Cholesky path is taken only when it
    equals the SVD's result.
    """

    __slots__ = ("_wait", "retry")

    def __init__(self, retry: int = 100) -> None:
        self.retry = int(retry)
        self._wait: dict[Hashable, int] = {}

    def try_now(self, key: Hashable) -> bool:
        """Whether to try the Cholesky path at level ``key`` now (counts a skipped call)."""
        w = self._wait.get(key, 0)
        if w > 0:
            self._wait[key] = w - 1
            return False
        return True

    def declined(self, key: Hashable) -> None:
        """The Cholesky path declined at ``key``: skip it for the next ``retry`` calls."""
        self._wait[key] = self.retry


def damped_gain_bound(damping: float = DEFAULT_DAMPING) -> float:
    """Upper bound ``1 / (sqrt(2) lambda)`` on every singular gain of the damped inverse."""
    return 1.0 / (math.sqrt(2.0) * damping)


def _svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin SVD ``A = U diag(s) Vt``; LAPACK gesdd directly (np.linalg.svd's wrapper costs more
    than the factorization at this size)."""
    U, s, Vt, info = _gesdd(A, compute_uv=1, full_matrices=0)
    if info != 0:  # gesdd did not converge (rare): fall back to the QR-iteration driver
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
    return U, s, Vt


def damped_gains(s: np.ndarray, damping: float, rank_tol: float) -> tuple[np.ndarray, int]:
    """Selective damped inverse gains ``sigma / (sigma^2 + lambda(sigma)^2)`` and the rank.

    Args:
        s: (r,) singular values, descending.
        damping: ``lambda`` (> 0).
        rank_tol: relative rank tolerance.

    Returns:
        ``(g, rank)``: (rank,) gains of the retained singular values and the numerical rank.
    """
    sl = s.tolist()  # r <= 6 values: plain floats beat numpy's per-call overhead here
    tol = rank_tol * max(1.0, sl[0]) if sl else 0.0
    lam2_max = damping * damping
    inv_eps2 = 1.0 / (2.0 * lam2_max)  # eps^2 = 2 lambda^2
    g = []
    for sigma in sl:
        if sigma <= tol:
            break  # descending: the rest are zeros too
        lam2 = lam2_max * (1.0 - sigma * sigma * inv_eps2)
        g.append(sigma / (sigma * sigma + (lam2 if lam2 > 0.0 else 0.0)))
    return np.array(g), len(g)


def prioritized_velocity(
    tasks: Sequence[TaskTerm],
    nv: int,
    *,
    damping: float = DEFAULT_DAMPING,
    rank_tol: float = DEFAULT_RANK_TOL,
) -> np.ndarray:
    """Joint velocity of a prioritized task stack (first task = highest priority).

    Args:
        tasks: the stack, highest priority first; each ``J`` is (m_k, nv).
        nv: number of joint velocities.
        damping: ``lambda`` of the selective damped inverse (see the module docstring).
        rank_tol: relative rank tolerance for the projectors.

    Returns:
        (nv,) joint velocity ``qdot`` in rad/s (or the joints' units).
    """
    qdot: np.ndarray | None = None
    N: np.ndarray | None = None
    last = len(tasks) - 1
    for k, term in enumerate(tasks):
        qdot, N = prioritized_step(
            term, qdot, N, nv, damping=damping, rank_tol=rank_tol, project=k < last
        )
    return np.zeros(nv) if qdot is None else qdot


def prioritized_step(
    term: TaskTerm,
    qdot: np.ndarray | None,
    N: np.ndarray | None,
    nv: int,
    *,
    damping: float = DEFAULT_DAMPING,
    rank_tol: float = DEFAULT_RANK_TOL,
    project: bool = True,
    memo: CholeskyMemo | None = None,
    key: Hashable = None,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """One level of the recursion: add task ``term`` below the stack solved so far.

    Args:
        term: the task to add.
        qdot: (nv,) velocity of the stack so far (None: empty stack, 0).
        N: (nv, nv) its null-space projector (None: identity).
        nv: number of joint velocities.
        project: also return the updated projector (False for the last task saves its
            products).
        memo, key: a :class:`CholeskyMemo` and this level's key in it (e.g. the stack's task
            names), so a level where the Cholesky path keeps declining goes straight to the
            SVD (the result is the same; only the cost differs).

    Returns:
        ``(qdot_k, N_k)``; ``N_k`` is the old ``N`` when ``project`` is False. Stacks that share
        a prefix (``[T_ee]`` and ``[T_ee, T_ic]``) can share these intermediate results.

    Two fast paths give the SVD's result to rounding (``tests/control/test_prioritized.py``
    checks them against :func:`svd_step`): a one-row ``Jbar`` (its SVD is its norm and
    direction) and a Cholesky factorization of ``Jbar Jbar^T`` when it certifies that every
    singular value is inverted exactly (:func:`cholesky_step`). Otherwise (near a
    singularity, or a task with a direction already taken) the damped SVD.
    """
    J, xdot = term
    Jbar = J if N is None else J @ N  # (m, nv)
    r = xdot if qdot is None else xdot - J @ qdot  # (m,) residual of this task
    m = Jbar.shape[0]
    if m == 1:
        jb = Jbar[0]  # (nv,)
        s2 = float(jb @ jb)
        if s2 < math.inf:  # finite (NaN fails too: left to the SVD path, which raises)
            return _row_step(jb, s2, float(r[0]), qdot, N, nv, damping, rank_tol, project)
    elif m > 1 and (memo is None or memo.try_now(key)):
        out = cholesky_step(Jbar, r, qdot, N, nv, damping, rank_tol, project)
        if out is not None:
            return out
        if memo is not None:
            memo.declined(key)
    return _svd_update(Jbar, r, qdot, N, nv, damping, rank_tol, project)


def svd_step(
    term: TaskTerm,
    qdot: np.ndarray | None,
    N: np.ndarray | None,
    nv: int,
    *,
    damping: float = DEFAULT_DAMPING,
    rank_tol: float = DEFAULT_RANK_TOL,
    project: bool = True,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """:func:`prioritized_step` by the damped SVD alone (the reference for its fast paths)."""
    J, xdot = term
    Jbar = J if N is None else J @ N  # (m, nv)
    r = xdot if qdot is None else xdot - J @ qdot  # (m,)
    return _svd_update(Jbar, r, qdot, N, nv, damping, rank_tol, project)


def _svd_update(
    Jbar: np.ndarray,
    r: np.ndarray,
    qdot: np.ndarray | None,
    N: np.ndarray | None,
    nv: int,
    damping: float,
    rank_tol: float,
    project: bool,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The damped-SVD update of ``(qdot, N)`` by ``Jbar`` (m, nv) and the residual ``r`` (m,)."""
    U, s, Vt = _svd(Jbar)
    g, rank = damped_gains(s, damping, rank_tol)
    if rank == 0:  # the task has no direction left in the null space
        return qdot, N
    Vr = Vt[:rank]  # (rank, nv)
    dq = Vr.T @ (g * (U[:, :rank].T @ r))  # (nv,)
    qdot = dq if qdot is None else qdot + dq
    if project:
        P = Vr.T @ Vr  # (nv, nv) projector onto the row space of Jbar
        N = _identity(nv) - P if N is None else N - P
    return qdot, N


def _row_step(
    jb: np.ndarray,
    s2: float,
    r0: float,
    qdot: np.ndarray | None,
    N: np.ndarray | None,
    nv: int,
    damping: float,
    rank_tol: float,
    project: bool,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The update for a one-row ``Jbar = jb^T`` (``jb`` (nv,), ``s2 = jb^T jb``, residual
    ``r0``): its SVD is ``sigma = |jb|``, ``v = jb / sigma`` (``u = 1``), so the damped step is
    ``jb g r0 / sigma`` and the projector ``jb jb^T / sigma^2`` (:func:`damped_gains`' gain)."""
    sigma = math.sqrt(s2)
    if sigma <= rank_tol * (sigma if sigma > 1.0 else 1.0):
        return qdot, N  # rank 0
    lam2 = damping * damping - 0.5 * s2  # lambda^2 (1 - sigma^2 / eps^2), eps^2 = 2 lambda^2
    g = sigma / (s2 + (lam2 if lam2 > 0.0 else 0.0))  # damped gain of sigma
    dq = jb * (g * r0 / sigma)  # (nv,)
    qdot = dq if qdot is None else qdot + dq
    if project:
        P = np.multiply.outer(jb, jb / s2)  # (nv, nv)
        N = _identity(nv) - P if N is None else N - P
    return qdot, N


def cholesky_step(
    Jbar: np.ndarray,
    r: np.ndarray,
    qdot: np.ndarray | None,
    N: np.ndarray | None,
    nv: int,
    damping: float = DEFAULT_DAMPING,
    rank_tol: float = DEFAULT_RANK_TOL,
    project: bool = True,
) -> tuple[np.ndarray | None, np.ndarray | None] | None:
    """The SVD path's update by Cholesky, when it provably gives the same result; else None.

    The SVD path inverts singular values ``sigma >= eps = sqrt(2) lambda`` exactly and keeps
    those above ``tol = rank_tol max(1, sigma_max)``. With ``A = Jbar Jbar^T = L L^T`` (m, m)
    and ``W = L^-1 Jbar`` (orthonormal rows spanning Jbar's row space), the exact inverse is
    ``dq = Jbar^T A^-1 r = W^T L^-1 r`` and the row-space projector ``W^T W``; these equal the
    SVD's when every ``sigma >= max(eps, tol)``, which holds when ``1 / ||L^-1||_F^2`` (a
    lower bound of ``sigma_min^2``) is at least ``eps^2`` and ``rank_tol^2 max(1, tr A)``
    (``tr A >= sigma_max^2``). About 2x cheaper than the SVD on a 6x7 ``Jbar``.

    Returns:
        ``(qdot + dq, N - W^T W)`` (``N`` unchanged when not ``project``; ``qdot``, ``N`` None
        read as 0 and I), or None when the bound cannot certify the condition (near a
        singularity, rank-deficient, non-finite): then use the SVD.
    """
    A = Jbar @ Jbar.T  # (m, m)
    L, info = _potrf(A, lower=1)  # (m, m), clean: upper triangle zero
    if info != 0:
        return None
    Li, info = _trtri(L, lower=1)  # (m, m) L^-1
    if info != 0:
        return None
    inv_s2 = float(np.vdot(Li, Li))  # ||L^-1||_F^2 >= 1 / sigma_min^2
    tr = float(A.trace())
    floor2 = rank_tol * rank_tol * (tr if tr > 1.0 else 1.0)
    eps2 = 2.0 * damping * damping
    if not inv_s2 * (eps2 if eps2 > floor2 else floor2) < 1.0:  # NaN fails too
        return None
    W = Li @ Jbar  # (m, nv)
    dq = W.T @ (Li @ r)  # (nv,)
    qdot = dq if qdot is None else qdot + dq
    if project:
        P = W.T @ W  # (nv, nv)
        N = _identity(nv) - P if N is None else N - P
    return qdot, N


_EYES: dict[int, np.ndarray] = {}


def _identity(n: int) -> np.ndarray:
    """A cached read-only (n, n) identity (``I - P`` makes a new array)."""
    eye = _EYES.get(n)
    if eye is None:
        eye = np.eye(n)
        eye.flags.writeable = False
        _EYES[n] = eye
    return eye


def nullspace_projector(
    J: np.ndarray, N: np.ndarray | None = None, *, rank_tol: float = DEFAULT_RANK_TOL
) -> np.ndarray:
    """Exact projector ``N - pinv(J N) J N`` onto the null space of ``J`` within ``N``, (nv, nv)."""
    nv = J.shape[1]
    Nk = np.eye(nv) if N is None else N
    _, s, Vt = _svd(J @ Nk)
    tol = rank_tol * max(1.0, float(s[0])) if s.size else 0.0
    Vr = Vt[: int(np.count_nonzero(s > tol))]  # (rank, nv)
    return Nk - Vr.T @ Vr
