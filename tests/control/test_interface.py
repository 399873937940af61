"""The controller contract helpers: symmetric mass matrix, default gains, the Protocol."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.interface import (
    Controller,
    ControllerContext,
    MassMatrixView,
    data_views,
    default_joint_gains,
)


def test_mass_matrix_view_mirrors_the_upper_triangle() -> None:
    """A matrix with only its upper triangle valid becomes the full symmetric one."""
    rng = np.random.default_rng(0)
    A = rng.standard_normal((7, 7))
    S = A + A.T
    U = np.triu(S) + np.tril(rng.standard_normal((7, 7)), -1)  # garbage below the diagonal
    np.testing.assert_array_equal(MassMatrixView(7)(U), S)


def test_default_gains_come_from_the_robot_or_the_torque_scaled_rule() -> None:
    """robot.gains joint_kp/joint_kd win; otherwise Kp = 2500 tau_max/max(tau_max) and
    Kd = 2 * 0.7 * sqrt(Kp M_ii)."""

    class R:
        gains = {"joint_kp": [1.0, 2.0], "joint_kd": [3.0, 4.0]}

    Kp, Kd = default_joint_gains(R())
    np.testing.assert_array_equal(Kp, [1.0, 2.0])
    np.testing.assert_array_equal(Kd, [3.0, 4.0])

    class T:
        gains = {}
        tau_max = np.array([100.0, 50.0])

    Kp, Kd = default_joint_gains(T(), np.diag([2.0, 0.5]))
    np.testing.assert_allclose(Kp, [2500.0, 1250.0])
    np.testing.assert_allclose(Kd, 1.4 * np.sqrt([5000.0, 625.0]))


def test_context_refuses_a_bad_period_and_controllers_satisfy_the_protocol() -> None:
    """dt must be positive; the baseline controllers are Controllers."""
    import pinocchio as pin

    from kinteach.control.position import JointPositionController, JointVelocityServo
    from kinteach.control.reference import JointReference

    model = pin.buildSampleModelManipulator()
    with pytest.raises(ValueError, match="dt"):
        ControllerContext(model, model.createData(), None, 0.0)
    ctx = ControllerContext(model, model.createData(), None, 1e-3)
    ref = JointReference(np.array([0.0, 1.0]), np.zeros((2, model.nq)))
    assert isinstance(JointPositionController(ctx, ref), Controller)
    assert isinstance(JointVelocityServo(ctx), Controller)


def test_data_views_follow_pinocchio_in_place_and_are_kept_per_data() -> None:
    """Views taken once hold each new state's M, nle and g (Pinocchio fills the Data's memory in
    place), and are reused for the same Data only; a copy taken instead would go stale (the
    control below)."""
    import pinocchio as pin

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    rng = np.random.default_rng(2)
    q0 = np.array(robot.home, dtype=float)
    pin.computeAllTerms(model, data, q0, np.zeros(model.nv))
    v = data_views(data)
    stale = data.M.copy()
    assert data_views(data, v) is v
    assert data_views(model.createData(), v) is not v
    for _ in range(3):
        q, qd = q0 + rng.uniform(-0.3, 0.3, model.nq), rng.uniform(-1.0, 1.0, model.nv)
        pin.computeAllTerms(model, data, q, qd)
        np.testing.assert_array_equal(v.M, data.M)
        np.testing.assert_array_equal(v.nle, data.nle)
        np.testing.assert_array_equal(v.g, data.g)
    assert not np.array_equal(stale, v.M)
