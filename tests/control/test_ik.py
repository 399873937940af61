"""IK: poses reached to tolerance within limits, paths followed, unreachable targets refused."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.ik import IK_TOL_M, IK_TOL_RAD, solve_ik, track_joint_trajectory
from kinteach.errors import InputError

PATH_TOL_M = 1e-6  # differential IK with two Newton steps per 1 ms sample (measured ~1e-12 m)
PATH_TOL_RAD = 1e-6


@pytest.fixture(scope="module")
def arm():
    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, _ = robot.pinocchio()
    return robot, model, robot.frame_id(model, "ee")


def _pose(model, fid, q):
    import pinocchio as pin

    d = model.createData()
    pin.framesForwardKinematics(model, d, q)
    return d.oMf[fid].translation.copy(), d.oMf[fid].rotation.copy()


def test_solve_ik_reaches_poses_of_random_configurations(arm) -> None:
    """From home, solve_ik reaches the pose of random in-limit configurations within its
    tolerances and returns a configuration inside the limits."""
    import pinocchio as pin

    robot, model, fid = arm
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_t = robot.home + rng.uniform(-0.5, 0.5, robot.nq)
        p_t, R_t = _pose(model, fid, q_t)
        q = solve_ik(model, fid, p_t, R_t, robot.home, robot.q_min, robot.q_max)
        p, R = _pose(model, fid, q)
        assert np.linalg.norm(p - p_t) < IK_TOL_M
        assert np.linalg.norm(pin.log3(R_t @ R.T)) < IK_TOL_RAD
        assert np.all(q >= robot.q_min) and np.all(q <= robot.q_max)


def test_solve_ik_position_only_stays_near_home(arm) -> None:
    """Without an orientation the null-space posture keeps the solution near home."""
    robot, model, fid = arm
    p_home, _ = _pose(model, fid, robot.home)
    q = solve_ik(model, fid, p_home + [0.0, 0.05, -0.05], None, robot.home)
    assert np.linalg.norm(_pose(model, fid, q)[0] - p_home - [0.0, 0.05, -0.05]) < IK_TOL_M
    assert np.abs(q - robot.home).max() < 0.5


def test_unreachable_start_is_an_input_error_naming_robot_frame_and_residual(arm) -> None:
    """A target 2 m away fails with the message of the run contract."""
    robot, model, fid = arm
    with pytest.raises(
        InputError,
        match=r"primitive start \[2\.0000, 0\.0000, 0\.5000\] is not "
        r"reachable by lwr4 frame ee \(residual .* mm",
    ):
        solve_ik(
            model,
            fid,
            [2.0, 0.0, 0.5],
            None,
            robot.home,
            robot_name="lwr4",
            frame_name="ee",
            max_iter=100,
        )


def test_track_joint_trajectory_follows_a_path_with_constant_orientation(arm) -> None:
    """FK of the tracked joint path lies on the Cartesian path and keeps the start
    orientation (1 s min-jerk, 0.15 m, at 1 kHz)."""
    import pinocchio as pin

    robot, model, fid = arm
    p0, R0 = _pose(model, fid, robot.home)
    s = np.linspace(0.0, 1.0, 1001)
    b = 10 * s**3 - 15 * s**4 + 6 * s**5
    P = p0 + b[:, None] * np.array([0.1, 0.1, -0.05])
    Q = track_joint_trajectory(model, fid, P, R0, robot.home, 1e-3)
    for k in range(0, 1001, 100):
        p, R = _pose(model, fid, Q[k])
        assert np.linalg.norm(p - P[k]) < PATH_TOL_M
        assert np.linalg.norm(pin.log3(R0 @ R.T)) < PATH_TOL_RAD


def test_track_joint_trajectory_refuses_a_path_out_of_reach(arm) -> None:
    """A path running 1.5 m out raises an InputError naming the first unreachable sample."""
    robot, model, fid = arm
    p0, R0 = _pose(model, fid, robot.home)
    P = p0 + np.linspace(0.0, 1.0, 500)[:, None] * np.array([-1.5, 0.0, 0.0])
    with pytest.raises(InputError, match="path sample .* is not reachable"):
        track_joint_trajectory(model, fid, P, R0, robot.home, 1e-3)
