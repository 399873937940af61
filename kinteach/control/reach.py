"""Reachability of a primitive's path, checked before a run (exit 2 instead of a bad run).

The path's positions, sampled every ``CHECK_PERIOD_S``, are followed from the start
configuration by position-only differential IK (``track_joint_trajectory``, the frame's
orientation free); the first sample whose position residual exceeds ``REACH_TOL_M`` is out of
reach (outside the workspace, past a joint limit, or through a singularity the arm cannot
cross). Every controller drives the position first, so this is the weakest condition any of
them needs; a run that fails it would only report a large tracking error.
"""

from __future__ import annotations

import numpy as np

from kinteach.errors import InputError

CHECK_PERIOD_S = 0.01  # path samples 10 ms apart (a primitive's motion is smooth at 100 Hz)
REACH_TOL_M = 1e-3
"""Largest position residual of a reachable sample [m]: a feasible path is followed to ~1e-7 m
by the two Newton steps per sample, an unreachable one leaves a residual of its distance to the
workspace border; 1 mm separates the two with room."""


def check_reachable(
    model,
    frame_id: int,
    t: np.ndarray,
    positions: np.ndarray,
    q0: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    *,
    robot_name: str = "the robot",
    frame_name: str = "ee",
    path: str | None = None,
) -> None:
    """InputError naming the first sample of ``positions`` (T, 3) [m] at times ``t`` (T,) [s]
    the frame cannot reach from ``q0`` (nq,) within ``REACH_TOL_M``, and its residual."""
    import pinocchio as pin

    from kinteach.control.ik import track_joint_trajectory

    t = np.asarray(t, dtype=float)
    P = np.asarray(positions, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else CHECK_PERIOD_S
    every = max(1, int(round(CHECK_PERIOD_S / dt)))
    idx = np.arange(0, len(t), every)  # and the last sample (np.unique would import numpy.ma)
    if idx[-1] != len(t) - 1:
        idx = np.r_[idx, len(t) - 1]
    Q = track_joint_trajectory(
        model, frame_id, P[idx], None, q0, every * dt, q_min=q_min, q_max=q_max,
        max_error_m=None,
    )  # fmt: skip
    data = model.createData()
    for k, q in zip(idx, Q, strict=True):
        pin.framesForwardKinematics(model, data, q)
        err = float(np.linalg.norm(data.oMf[frame_id].translation - P[k]))
        if err > REACH_TOL_M:
            pos = ", ".join(f"{x:.4f}" for x in P[k])
            raise InputError(
                f"primitive sample at t = {t[k]:.3f} s [{pos}] is not reachable by "
                f"{robot_name} frame {frame_name} (residual {1e3 * err:.2f} mm; outside the "
                "workspace, past a joint limit or through a singularity)",
                path=path,
            )
