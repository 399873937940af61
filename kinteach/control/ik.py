"""Inverse kinematics for one frame: a pose by damped least squares, a path by differential IK.

Errors are in the world frame: ``e_p = p* - p`` [m] and ``e_R = log3(R* R^T)`` [rad] (the
rotation vector taking the current orientation to the target, world coordinates), matched by
Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian ``J = [Jv; Jw]`` (6, nv).

Damped least squares [Wampler1986]: ``dq = J^T (J J^T + lambda^2 I)^-1 e`` plus a posture term
projected into the task's null space, ``(I - J^+ J) k_0 (q_0 - q)``, so the redundant joints stay
near ``q_0`` instead of drifting.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from kinteach.errors import InputError

IK_TOL_M = 1e-5  # solve_ik position tolerance [m] (0.01 mm: far below any tracking tolerance)
IK_TOL_RAD = 1e-4  # solve_ik orientation tolerance [rad] (0.006 deg)
IK_DAMPING = 1e-3  # DLS damping lambda [m]: bias < 0.01 % where J's singular values are > 0.1 m
TRACK_MAX_ERROR_M = 1e-3  # track_joint_trajectory: largest accepted error of a path sample [m]
IK_MAX_STEP = 0.2  # largest joint step of one solve_ik iteration [rad] (keeps Newton local)


def _task_error(oMf, p_target: np.ndarray, R_target: np.ndarray | None) -> np.ndarray:
    import pinocchio as pin

    e_p = p_target - oMf.translation  # (3,)
    if R_target is None:
        return e_p
    e_R = pin.log3(R_target @ oMf.rotation.T)  # (3,) world-frame rotation vector
    return np.concatenate([e_p, e_R])  # (6,)


def _dls_step(J: np.ndarray, e: np.ndarray, damping: float) -> np.ndarray:
    """``J^T (J J^T + lambda^2 I)^-1 e`` (nv,)."""
    JJt = J @ J.T  # (m, m)
    JJt[np.diag_indices_from(JJt)] += damping * damping
    return J.T @ np.linalg.solve(JJt, e)


SECONDARY_STALL_RAD = 1e-7  # a prioritized solve has converged when its step is below this


def _prioritized_step(
    Jp: np.ndarray, e_p: np.ndarray, JR: np.ndarray, e_R: np.ndarray, damping: float
) -> np.ndarray:
    """Position first, orientation in its null space (successive projection), (nv,)."""
    dq1 = _dls_step(Jp, e_p, damping)  # (nv,)
    N = np.eye(Jp.shape[1]) - np.linalg.pinv(Jp, rcond=1e-6) @ Jp  # (nv, nv)
    JRN = JR @ N  # (3, nv)
    return dq1 + N @ _dls_step(JRN, e_R - JR @ dq1, max(damping, 1e-2))


def solve_ik(
    model,
    frame_id: int,
    p_target: Sequence[float] | np.ndarray,
    R_target: np.ndarray | None,
    q_init: np.ndarray,
    q_min: np.ndarray | None = None,
    q_max: np.ndarray | None = None,
    *,
    robot_name: str = "the robot",
    frame_name: str | None = None,
    tol_m: float = IK_TOL_M,
    tol_rad: float = IK_TOL_RAD,
    max_iter: int = 500,
    damping: float = IK_DAMPING,
    posture_gain: float = 0.1,
    R_secondary: np.ndarray | None = None,
) -> np.ndarray:
    """Joint configuration (nq,) [rad] putting frame ``frame_id`` at ``p_target`` (3,) [m].

    ``R_target`` (3, 3): the frame's world orientation too (6-D task), or ``None`` for position
    only (3-D task). ``R_secondary`` (3, 3), with ``R_target=None``: an orientation sought as a
    lower-priority task, inside the position task's null space (successive projection: ``dq =
    J_p# e_p + (J_R N_p)# (e_R - J_R J_p# e_p)``), so a 6-DoF arm reaches every position it can
    and turns toward ``R_secondary`` as far as that allows; only the position must converge
    (no posture term then). Otherwise starts at ``q_init`` (e.g. the robot's home) and stays near
    it through a null-space posture term of ``posture_gain`` per iteration. Joint limits
    ``q_min``/``q_max`` [rad] (default: the model's) are kept by clamping; a joint at a limit
    that the step pushes further out is removed from the next solve (a one-pass active set).

    Converged when ``|e_p| < tol_m`` and ``|e_R| < tol_rad``. Otherwise raises ``InputError``
    "primitive start [x, y, z] is not reachable by <robot> frame <f> (residual ... mm)".
    """
    import pinocchio as pin

    p_target = np.asarray(p_target, dtype=float).reshape(3)
    q_min = model.lowerPositionLimit if q_min is None else np.asarray(q_min, dtype=float)
    q_max = model.upperPositionLimit if q_max is None else np.asarray(q_max, dtype=float)
    q0 = np.clip(np.asarray(q_init, dtype=float), q_min, q_max)  # (nq,)
    data = model.createData()
    q = q0.copy()
    eps = 1e-9
    err_p = err_r = np.inf
    for _ in range(max_iter):
        J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)  # (6, nv)
        e = _task_error(data.oMf[frame_id], p_target, R_target)  # (3,) or (6,)
        err_p = float(np.linalg.norm(e[:3]))
        err_r = 0.0 if R_target is None else float(np.linalg.norm(e[3:]))
        if err_p < tol_m and err_r < tol_rad:
            return q
        if R_secondary is not None:
            e_R = pin.log3(R_secondary @ data.oMf[frame_id].rotation.T)  # (3,)
            dq = _prioritized_step(J[:3], e, J[3:], e_R, damping)
            if err_p < tol_m and float(np.linalg.norm(dq)) < SECONDARY_STALL_RAD:
                return q
            n = float(np.linalg.norm(dq))
            if n > IK_MAX_STEP:
                dq *= IK_MAX_STEP / n
            q = np.clip(q + dq, q_min, q_max)
            continue
        J = J[: e.shape[0]]  # (m, nv)
        free = np.ones(model.nv, dtype=bool)
        for _pass in range(2):
            Jf = J[:, free]  # (m, nfree)
            dq = np.zeros(model.nv)
            dq[free] = _dls_step(Jf, e, damping)
            # null-space posture toward q_init (exact projector of the damped inverse)
            Jpinv = np.linalg.pinv(Jf, rcond=1e-6)  # (nfree, m)
            N = np.eye(int(free.sum())) - Jpinv @ Jf  # (nfree, nfree)
            dq[free] += N @ (posture_gain * (q0 - q)[free])
            blocked = ((q <= q_min + eps) & (dq < 0.0)) | ((q >= q_max - eps) & (dq > 0.0))
            if not np.any(blocked & free):
                break
            free &= ~blocked
        n = float(np.linalg.norm(dq))
        if n > IK_MAX_STEP:
            dq *= IK_MAX_STEP / n
        q = np.clip(q + dq, q_min, q_max)
    if R_secondary is not None and err_p < tol_m:
        return q  # position reached; the orientation went as far as the null space allows
    where = frame_name if frame_name is not None else model.frames[frame_id].name
    pos = ", ".join(f"{x:.4f}" for x in p_target)
    extra = "" if R_target is None else f", orientation residual {np.degrees(err_r):.2f} deg"
    raise InputError(
        f"primitive start [{pos}] is not reachable by {robot_name} frame {where} "
        f"(residual {1e3 * err_p:.2f} mm{extra})"
    )


def track_joint_trajectory(
    model,
    frame_id: int,
    positions: np.ndarray,
    R_const: np.ndarray | None,
    q0: np.ndarray,
    dt: float,
    *,
    q_min: np.ndarray | None = None,
    q_max: np.ndarray | None = None,
    posture_gain: float = 1.0,
    iterations: int = 2,
    damping: float = IK_DAMPING,
    max_error_m: float | None = TRACK_MAX_ERROR_M,
    frame_name: str | None = None,
    R_secondary: np.ndarray | None = None,
) -> np.ndarray:
    """Joint path ``Q`` (T, nq) [rad] moving frame ``frame_id`` along ``positions`` (T, 3) [m].

    Differential IK, one sample ``dt`` [s] apart: from ``Q[k-1]``, ``iterations`` Newton steps
    ``dq = J^+ e + (I - J^+ J) posture_gain dt (q0 - q)`` on the error ``e`` to sample ``k``
    (position, plus the orientation error to ``R_const`` (3, 3) when given: the frame's
    orientation held constant as in [Saveriano2015] IV). ``posture_gain`` [1/s] pulls the
    redundant joints back toward ``q0`` (nq,) at that rate. ``Q[0]`` is ``q0`` corrected onto
    ``positions[0]``. Each sample is reached to about 1e-7 m (second order in the step) when the
    path is feasible; joints are clamped to ``q_min``/``q_max`` (default: the model's).

    Raises ``InputError`` naming the sample and the residual when a sample's position error
    exceeds ``max_error_m`` [m] (the path leaves the reachable workspace or runs into a joint
    limit or singularity); ``None`` accepts any error. ``R_secondary`` (3, 3), with
    ``R_const=None``: the orientation as a lower-priority task in the position's null space
    (``solve_ik``'s successive projection; no posture term then).
    """
    import pinocchio as pin

    P = np.asarray(positions, dtype=float)  # (T, 3)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"track_joint_trajectory needs positions (T, 3), got {P.shape}")
    q_min = model.lowerPositionLimit if q_min is None else np.asarray(q_min, dtype=float)
    q_max = model.upperPositionLimit if q_max is None else np.asarray(q_max, dtype=float)
    q_rest = np.asarray(q0, dtype=float).copy()  # (nq,)
    data = model.createData()
    m = 3 if R_const is None else 6
    eye = np.eye(model.nv)
    lam2I = damping * damping * np.eye(m)
    Q = np.empty((P.shape[0], model.nq))
    q = q_rest.copy()
    k_post = posture_gain * dt
    for k in range(P.shape[0]):
        for it in range(iterations):
            if R_secondary is not None:
                J6 = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
                e = _task_error(data.oMf[frame_id], P[k], None)  # (3,)
                e_R = pin.log3(R_secondary @ data.oMf[frame_id].rotation.T)  # (3,)
                q = np.clip(q + _prioritized_step(J6[:3], e, J6[3:], e_R, damping), q_min, q_max)
                continue
            J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[:m]
            e = _task_error(data.oMf[frame_id], P[k], R_const)  # (m,)
            Jpinv = J.T @ np.linalg.inv(J @ J.T + lam2I)  # (nv, m) damped pseudo-inverse
            dq = Jpinv @ e  # (nv,)
            if it == 0:  # posture once per sample, so its rate is posture_gain [1/s]
                dq += (eye - Jpinv @ J) @ (k_post * (q_rest - q))
            q = np.clip(q + dq, q_min, q_max)
        Q[k] = q
        # e is the error before the last Newton step: an upper bound of the final one
        if max_error_m is not None and float(np.linalg.norm(e[:3])) > max_error_m:
            err = float(np.linalg.norm(e[:3]))
            where = frame_name if frame_name is not None else model.frames[frame_id].name
            pos = ", ".join(f"{x:.4f}" for x in P[k])
            raise InputError(
                f"path sample {k} [{pos}] is not reachable by frame {where} "
                f"(residual {1e3 * err:.2f} mm; outside the workspace, at a joint limit "
                f"or a singularity)"
            )
    return Q
