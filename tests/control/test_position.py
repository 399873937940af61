"""Joint position control tracks a Cartesian primitive on the simulated lwr4 (no teacher)."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.interface import ControllerContext
from kinteach.control.reference import CartesianReference

DT = 1e-3
TRACK_TOL_M = 1e-3  # asked for: within 1 mm at the EE (measured ~0.1 mm)
SERVO_TOL_RAD = 2e-3  # joint servo error on a 0.3 rad/s ramp (measured below 1e-3 rad)


def _run(sim, ctrl, q0, steps, on_step):
    import mujoco
    import pinocchio as pin

    robot, model, data, mj, md = sim
    mj.set_state(md, q0, np.zeros(model.nv))
    ctrl.reset(0.0, q0, np.zeros(model.nv))
    for k in range(steps):
        q, qd = mj.get_state(md)
        pin.computeAllTerms(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        tau = ctrl.step(k * DT, q, qd)
        on_step(k * DT, q, qd)
        mj.set_torque(md, tau)
        mujoco.mj_step(mj.model, md)


@pytest.mark.slow
def test_position_control_tracks_a_cartesian_primitive_within_1_mm(sim) -> None:
    """Start by IK at the path's start, track a 2 s, 0.22 m min-jerk move (tool orientation
    held) through differential IK + stiff PD: the EE stays within 1 mm of the reference."""
    import pinocchio as pin

    from kinteach.control.ik import solve_ik
    from kinteach.control.position import JointPositionController

    robot, model, data, _mj, _md = sim
    fid = robot.frame_id(model, "ee")
    d0 = model.createData()
    pin.framesForwardKinematics(model, d0, robot.home)
    p_home, R_home = d0.oMf[fid].translation.copy(), d0.oMf[fid].rotation.copy()
    p_start = p_home + [-0.05, 0.05, -0.1]
    q0 = solve_ik(model, fid, p_start, R_home, robot.home, robot.q_min, robot.q_max)
    s = np.linspace(0.0, 1.0, 201)
    b = 10 * s**3 - 15 * s**4 + 6 * s**5
    ref = CartesianReference(0.2 + 2.0 * s, p_start + b[:, None] * [0.15, 0.15, 0.05])
    ctx = ControllerContext(model, data, robot, DT)
    ctrl = JointPositionController.from_cartesian(ctx, "ee", fid, ref, q0)
    errs = []
    _run(
        sim,
        ctrl,
        q0,
        2600,
        lambda t, q, qd: errs.append(np.linalg.norm(data.oMf[fid].translation - ref.at(t)[0])),
    )
    assert max(errs) < TRACK_TOL_M
    assert ctrl.telemetry()["ref"]["ee"][0].shape == (3,)


def test_joint_velocity_servo_tracks_an_integrated_velocity(sim) -> None:
    """Commanding a constant qdot for 0.5 s: q_d advances by qdot * t and q follows it."""
    from kinteach.control.position import JointVelocityServo

    robot, model, data, _mj, _md = sim
    ctx = ControllerContext(model, data, robot, DT)
    servo = JointVelocityServo(ctx)
    qdot = np.array([0.3, -0.3, 0.2, 0.3, -0.2, 0.3, 0.3])
    last = {}

    def on_step(t, q, qd):
        servo.command(qdot)
        last["q"] = q

    _run(sim, servo, robot.home, 500, on_step)  # reset: qdot = 0 at step 0, commanded after
    np.testing.assert_allclose(servo.q_d, robot.home + qdot * 499 * DT, atol=1e-9)
    assert np.abs(last["q"] - (robot.home + qdot * 498 * DT)).max() < SERVO_TOL_RAD


def test_position_control_drops_the_orientation_where_keeping_it_leaves_the_path() -> None:
    """justin19's right hand rising along the recorded dance (0-1.2 s of demos/dance): holding
    the start orientation below the position makes the differential IK's clipped steps leave
    the path at 0.77 s (the control: that IK raises); position control then follows the
    position alone, within 1 mm of every sample."""
    from pathlib import Path

    import pinocchio as pin

    from kinteach.control.ik import solve_ik, track_joint_trajectory
    from kinteach.control.interface import ControllerContext
    from kinteach.control.position import joint_path_from_cartesian
    from kinteach.control.reference import CartesianReference
    from kinteach.demo.readers import read_demos
    from kinteach.errors import InputError
    from kinteach.robot import load_robot

    root = Path(__file__).resolve().parents[2]
    cols = ["r_hand.x", "r_hand.y", "r_hand.z"]
    demo = read_demos([root / "demos" / "dance" / "observational.csv"], cols)[0]
    keep = demo.t <= 1.2
    ref = CartesianReference(demo.t[keep], demo.data[keep], dt=1e-3)
    robot = load_robot("justin19")
    model, data = robot.pinocchio()
    fid = robot.frame_id(model, "r_hand")
    pin.framesForwardKinematics(model, data, robot.home)
    P = ref.table[0]
    q0 = solve_ik(model, fid, P[0], None, robot.home, robot.q_min, robot.q_max,
                  R_secondary=data.oMf[fid].rotation.copy())  # fmt: skip
    pin.framesForwardKinematics(model, data, q0)
    R0 = data.oMf[fid].rotation.copy()
    with pytest.raises(InputError, match="not reachable"):
        track_joint_trajectory(model, fid, P, None, q0, 1e-3, q_min=robot.q_min,
                               q_max=robot.q_max, R_secondary=R0)  # fmt: skip
    ctx = ControllerContext(model, model.createData(), robot, 1e-3)
    Q, R_ref = joint_path_from_cartesian(ctx, fid, ref, q0)
    assert np.allclose(R_ref, R0)
    err = []
    for q, p in zip(Q, P, strict=True):
        pin.framesForwardKinematics(model, data, q)
        err.append(float(np.linalg.norm(data.oMf[fid].translation - p)))
    assert max(err) < 1e-3, max(err)
