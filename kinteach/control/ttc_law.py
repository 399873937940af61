"""TTC's velocity law in numpy, piece by piece: task rows, the speed limit and the brake.

The pieces of steps 3-4 of ``kinteach.control.ttc_controller``'s docstring that are not the
prioritized IK itself (``kinteach.control.prioritized``): the contact point's rows of ``T_ic``
(eq. 6), the saturated task feedback, the joint speed limit that keeps the primitives' tasks
first and the brake at the joint limits. They are the reference form; ``TTCCore``
(``kinteach.native``) computes the same in C (``tests/native/test_ttc_core.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from kinteach.control.prioritized import TaskTerm, cholesky_step

ACTIVE_WEIGHT = 1e-6
"""Definitions with a smaller weight are not solved: qdot changes by < 1e-6 * max ||qdot^j||."""

SETTLED_S = 3.0
"""s, for the default 0.3 s settling time (scaled with ``ttc_settling``: 10 settling times): a
target held this long has weights equal to e_target within ~1e-20 (all poles at -omega, omega
~ 19/s), so eq. 2 is no longer stepped until the target changes."""

DIRECTION_MIN_N = 1.0
"""N: ``along_force`` takes the push direction ``n = f_e / ||f_e||`` from estimates at least
this strong and holds it below (a fading or noisy estimate keeps the last direction; the task
velocity ``c n^T f_e`` then falls continuously to 0 with the force)."""

LIMIT_BRAKE_S = 0.05
"""s: the commanded speed of a joint toward its limit is at most its distance to the limit over
this time (``q_d`` then nears the limit exponentially instead of reaching it at full speed).
Without it a joint driven into its limit by the tasks ran its servo's reference into the clip at
up to 2 rad/s, overshot into the simulated end stop and pressed there (justin19's elbow under
the dance's rising hand: -58 N m read by the observer as a contact, then T_ic took over). Acts
only within ``v_max * LIMIT_BRAKE_S`` (0.1-0.18 rad) of a limit."""

MAX_TASK_SPEED = 0.25
"""m/s: largest feedback velocity of a position task (the error is clipped to this / K_p), so
returning to the reference after the teacher let go (the EE may be centimetres away after a
strong push) runs at most at this speed (plus the reference's own velocity)."""


def first_task(term: TaskTerm, project: bool) -> tuple[np.ndarray | None, np.ndarray | None]:
    """First level of prioritized IK by Cholesky, when it provably equals the SVD path.

    ``prioritized_step(term, None, None, nv)`` inverts singular values ``sigma >= eps =
    sqrt(2) lambda`` exactly; :func:`~kinteach.control.prioritized.cholesky_step` gives the
    same ``qdot = J^T (J J^T)^-1 xdot`` and ``N = I - W^T W`` (``W = L^-1 J``) when it can
    certify that every ``sigma >= eps``. (``prioritized_step`` takes this path itself.)

    Returns:
        ``(qdot (nv,), N (nv, nv) | None)``, or ``(None, None)`` when the bound cannot certify
        the condition (near a singularity): then use ``prioritized_step``.
    """
    J, xdot = term
    out = cholesky_step(J, xdot, None, None, J.shape[1], project=project)
    return (None, None) if out is None else out


def push_row(J: np.ndarray, r: Sequence[float], n: Sequence[float]) -> np.ndarray:
    """``n^T J_C`` (1, nv): the contact point's speed along ``n`` per joint velocity.

    ``J`` (6, nv) is the world-aligned Jacobian ``[Jv; Jw]`` of a joint frame, ``r`` (3,) the
    contact point minus that frame's origin (world) and ``n`` (3,) a unit direction (world).
    With ``J_C = Jv - [r]_x Jw`` (the point's (3, nv) Jacobian) and ``n^T [r]_x w = -(r x n)^T
    w``: ``n^T J_C = [n; r x n]^T J``, one (6,) @ (6, nv) product.
    """
    rx, ry, rz = r
    n0, n1, n2 = n
    a = np.array([n0, n1, n2, ry * n2 - rz * n1, rz * n0 - rx * n2, rx * n1 - ry * n0])  # (6,)
    return (a @ J).reshape(1, -1)  # (1, nv)


def point_jacobian_rows(J: np.ndarray, r: Sequence[float]) -> np.ndarray:
    """``J_C = Jv - [r]_x Jw = [I, -[r]_x] J`` (3, nv): the Jacobian of the point ``r`` (3,)
    (world, relative to the frame's origin) fixed to the frame whose world-aligned Jacobian
    ``[Jv; Jw]`` is ``J`` (6, nv); one (3, 6) @ (6, nv) product."""
    rx, ry, rz = r
    K = np.array(
        [
            [1.0, 0.0, 0.0, 0.0, rz, -ry],
            [0.0, 1.0, 0.0, -rz, 0.0, rx],
            [0.0, 0.0, 1.0, ry, -rx, 0.0],
        ]
    )  # (3, 6)
    return K @ J  # (3, nv)


def point_in_frame(
    R: Sequence[Sequence[float]], o: Sequence[float], p: Sequence[float]
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """``(R^T (p - o), p - o)`` in Python floats: the world point ``p`` (3,) in the frame of
    rotation ``R`` (3, 3) and origin ``o`` (3,) (``SE3(R, o).actInv(p)``), and its world
    offset from the origin."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    d0, d1, d2 = p[0] - o[0], p[1] - o[1], p[2] - o[2]
    local = (
        r00 * d0 + r10 * d1 + r20 * d2,
        r01 * d0 + r11 * d1 + r21 * d2,
        r02 * d0 + r12 * d1 + r22 * d2,
    )
    return local, (d0, d1, d2)


def rotate(R: Sequence[Sequence[float]], x: Sequence[float]) -> tuple[float, float, float]:
    """``R x`` (3,) in Python floats, ``R`` (3, 3) as nested lists."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    x0, x1, x2 = x
    return (
        r00 * x0 + r01 * x1 + r02 * x2,
        r10 * x0 + r11 * x1 + r12 * x2,
        r20 * x0 + r21 * x1 + r22 * x2,
    )


def clip_error(e0: float, e1: float, e2: float, e_max2: float) -> tuple[float, float, float]:
    """The position error ``e`` (3 floats, m) scaled down to ``||e||^2 <= e_max2`` (m^2), so
    ``K_p e`` is at most ``MAX_TASK_SPEED`` (:data:`MAX_TASK_SPEED`)."""
    n2 = e0 * e0 + e1 * e1 + e2 * e2
    if n2 > e_max2:
        k = math.sqrt(e_max2 / n2)
        return k * e0, k * e1, k * e2
    return e0, e1, e2


def brake(qdot: np.ndarray, q_d: np.ndarray, q_min: np.ndarray, q_max: np.ndarray) -> np.ndarray:
    """``qdot`` (nv,) [rad/s] with each joint's speed toward its limit at most the distance of
    ``q_d`` (nv,) [rad] to it over ``LIMIT_BRAKE_S`` (:data:`LIMIT_BRAKE_S`)."""
    k = 1.0 / LIMIT_BRAKE_S
    lo = (q_min - q_d) * k  # (nv,) <= 0 inside the limits, rad/s
    hi = (q_max - q_d) * k  # (nv,) >= 0
    if np.any(qdot < lo) or np.any(qdot > hi):
        return np.minimum(np.maximum(qdot, lo), hi)
    return qdot


def _largest_step(base: np.ndarray, d: np.ndarray, v: np.ndarray) -> float:
    """The largest ``a`` in [0, 1] with ``|base + a d| <= v`` per joint, for ``|base| <= v``."""
    nz = np.abs(d) > 1e-12
    if not nz.any():
        return 1.0
    hi = (np.copysign(v[nz], d[nz]) - base[nz]) / d[nz]  # >= 0
    return min(1.0, float(hi.min()))


def speed_limit(
    qdot: np.ndarray,
    q0: np.ndarray,
    v: np.ndarray,
    inv_v: np.ndarray,
    position_level: Callable[[], np.ndarray] | None,
) -> tuple[np.ndarray, float]:
    """``qdot`` (nv,) [rad/s] within the joint speed limits ``v`` (nv,) [rad/s] (``inv_v =
    1 / v``), the primitives' tasks kept first.

    ``q0`` (nv,) is the free-motion definition's solution ``qdot^0`` (``[T_ee]`` or
    ``[T_ee, T_ns]``). The part beyond it, ``delta = qdot - qdot^0`` (what the teacher's task
    adds), is scaled by the largest ``alpha`` in [0, 1] that keeps every joint within
    ``v_max``; only if ``qdot^0`` alone exceeds them is the result scaled uniformly.
    ``qdot^0 + alpha delta`` is again a convex combination of the ``qdot^j`` (weights
    ``1 - alpha + alpha w_0`` and ``alpha w_j``), so Theorem 1's bound holds with ``qdot^0``
    among them.

    With the orientation below the position (``position_level`` given: it solves ``[T_ee.p]``),
    ``qdot^0`` beyond the limits yields its orientation first: from the position level's
    solution ``qdot^p``, the orientation's part ``qdot^0 - qdot^p`` is scaled by the largest
    ``beta`` in [0, 1] that keeps every joint within ``v_max`` (a fast path that the wrist
    cannot also keep level is followed, turning the frame); only if ``qdot^p`` alone exceeds
    them is it scaled uniformly. ``qdot^p + beta (qdot^0 - qdot^p)`` is a convex combination of
    the two, so the bound holds with ``qdot^p`` among them.

    Returns:
        ``(qdot, max(||qdot^0||, ||qdot^p||))``.
    """
    inside = bool(np.all(np.abs(q0) <= v))
    delta = qdot - q0  # (nv,)
    alpha = _largest_step(q0, delta, v) if inside else 0.0
    out = q0 + alpha * delta
    bound = float(np.linalg.norm(q0))
    if not inside and position_level is not None:  # the orientation yields first
        qp = position_level()  # (nv,) [T_ee.p]
        out = qp
        if np.all(np.abs(qp) <= v):
            d = q0 - qp  # (nv,) the orientation's part
            if (np.abs(d) > 1e-12).any():
                out = qp + _largest_step(qp, d, v) * d
        bound = max(bound, float(np.linalg.norm(qp)))
    ratio = max(map(abs, (out * inv_v).tolist()))
    if ratio > 1.0:
        out = out / ratio
    return out, bound


class NullspaceTask(NamedTuple):
    """``T_ns``: a second frame's primitive (3-D position), sampled at the control period."""

    frame: str
    fid: int  # the frame's Pinocchio id
    P: list[list[float]]  # (K, 3) positions, m, as Python lists (read one row a step)
    V: list[list[float]]  # (K, 3) velocities, m/s
    P_table: np.ndarray  # (K, 3) the same positions, contiguous (``TTCCore`` reads them)
    V_table: np.ndarray  # (K, 3)

    @property
    def last(self) -> int:
        """Index of the last row (the reference is held there after the primitive ends)."""
        return len(self.P) - 1

    def at(self, k: int) -> tuple[list[float], Sequence[float]]:
        """``(p_ref (3,) m, v_ref (3,) m/s)`` at step ``k``; past the end, the last position
        at rest."""
        last = len(self.P) - 1
        if k < last:
            return self.P[k], self.V[k]
        return self.P[last], (0.0, 0.0, 0.0)


class Contact(NamedTuple):
    """The touched link's joint and the contact point, from the latest force estimate."""

    joint: int  # Pinocchio joint id moving the touched link
    local: tuple[float, float, float]  # the point in the joint's frame, m
    offset: tuple[float, float, float] | None  # p - o (world, m) at the estimate's step; None
    # after a step without a new estimate (then R local at the joint's current pose)
