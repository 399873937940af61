"""Locking joints (kinteach.robot.lock): a locked joint becomes fixed at its value, and every
link keeps the pose it had in the full robot at that value."""

from __future__ import annotations

import numpy as np

from kinteach.robot import load_robot
from kinteach.robot.lock import lock_joints, matrix_rpy
from kinteach.robot.urdf import rpy_matrix


def test_matrix_rpy_inverts_rpy_matrix() -> None:
    """matrix_rpy(rpy_matrix(r, p, y)) gives back the rotation (to 1e-12), gimbal lock too."""
    rng = np.random.default_rng(0)
    for rpy in [*rng.uniform(-3, 3, size=(50, 3)), (0.3, np.pi / 2, -0.2), (0, -np.pi / 2, 1)]:
        R = rpy_matrix(np.asarray(rpy))
        assert np.abs(rpy_matrix(np.asarray(matrix_rpy(R))) - R).max() <= 1e-12


def test_locked_robot_has_the_full_robots_poses(tmp_path) -> None:
    """Locking lwr4's joint_a3 at 0.7 rad gives a 6-joint robot whose links sit where the full
    robot puts them with q3 = 0.7 (<= 1e-12 m)."""
    import pinocchio as pin

    full = load_robot("lwr4")
    text = lock_joints(full.urdf_text, {"joint_a3": 0.7}, full.urdf_path)
    (tmp_path / "robot.urdf").write_text(text)
    locked = load_robot(str(tmp_path / "robot.urdf"), frames={"ee": "flange"})
    assert locked.joint_names == tuple(n for n in full.joint_names if n != "joint_a3")
    q = np.array([0.1, 0.4, 0.0, -1.0, 0.3, 0.5, -0.2])
    q[2] = 0.7
    mf, df = full.pinocchio()
    ml, dl = locked.pinocchio()
    pin.framesForwardKinematics(mf, df, q)
    pin.framesForwardKinematics(ml, dl, np.delete(q, 2))
    for link in full.links:
        a = df.oMf[full.frame_id(mf, link)].homogeneous
        b = dl.oMf[locked.frame_id(ml, link)].homogeneous
        assert np.abs(a - b).max() <= 1e-12, link
