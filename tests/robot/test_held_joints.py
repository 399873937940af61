"""Gripper joints of named robots held by a joint servo in the simulation (Robot.held).

The controllers' Pinocchio model has them locked; MuJoCo keeps them as joints driven by
position actuators at their home value. Skipped without example-robot-data.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.robot.catalog import package_root

pytestmark = pytest.mark.skipif(
    package_root() is None, reason="example-robot-data is not installed"
)

DT = 1e-3
PUSH_N = 2.0  # N on a finger link, 1.0-1.5 s
HOLD_TOL = 5e-3  # m or rad: a held joint's sag under gravity, g / (l w^2) rad for a link whose
# centre of mass is l from the joint (w = 2 pi 40 Hz: 0.16 mm at the finger's mass, 2.6 mrad on
# tiago's hand, measured)
RETURN_TOL = 1e-3  # m or rad: after the push, back where it was before within this (tiago's
# phalanges, touching one another, settle up to 0.45 mrad off where they were: friction)
ARM_TOL_RAD = 2e-3  # the arm's joints stay at home under their PD + gravity


def _hold_run(name: str, servo: bool = True):
    """3 s at home: the arm under joint PD + Pinocchio gravity, a 2 N push on the first held
    joint's link from 1.0 to 1.5 s. Returns (t (T,), held deviations (T, h), arm error (T,),
    the pushed joint's column)."""
    import mujoco
    import pinocchio as pin

    from kinteach.control.interface import default_joint_gains
    from kinteach.robot import load_robot

    robot = load_robot(name)
    model, data = robot.pinocchio()
    mj = robot.mujoco(timestep=DT)
    if not servo:  # the mechanism switched off: the held joints' actuators give no force
        for _qa, _da, act, _v in mj.held:
            if act >= 0:
                mj.model.actuator_gainprm[act, 0] = 0.0
                mj.model.actuator_biasprm[act, 1:3] = 0.0
    md = mujoco.MjData(mj.model)
    mj.set_state(md, robot.home, np.zeros(robot.nq))
    pin.crba(model, data, robot.home)
    Kp, Kd = default_joint_gains(robot, data.M, DT)
    servoed = [(qa, v) for qa, _da, act, v in mj.held if act >= 0]
    pushed = next(
        j.child for j in (robot.sim_urdf.joints[n] for n in robot.held) if j.child in mj.link_body
    )
    body = mj.link_body[pushed]
    T, D, A = [], [], []
    for k in range(3000):
        q, qd = mj.get_state(md)
        tau = pin.computeGeneralizedGravity(model, data, q) + Kp * (robot.home - q) - Kd * qd
        mj.set_torque(md, tau)
        md.xfrc_applied[body] = 0.0
        if 1000 <= k < 1500:
            md.xfrc_applied[body, :3] = (0.0, PUSH_N, 0.0)
        mujoco.mj_step(mj.model, md)
        T.append(k * DT)
        D.append([md.qpos[qa] - v for qa, v in servoed])
        A.append(float(np.abs(mj.get_state(md)[0] - robot.home).max()))
    return np.array(T), np.array(D), np.array(A)


@pytest.mark.parametrize("name", ["panda", "tiago"])
def test_gripper_joints_are_simulated_and_held(name: str) -> None:
    """panda's fingers and tiago's hand: kept in MuJoCo (not in the controllers' joints),
    within 5 mm / 5 mrad of home under gravity (0-1 s), moved by a 2 N push on a finger
    (1.0-1.5 s) and back where they were within 1 mm / 1 mrad (2.5-3 s), while the arm
    holds its pose."""
    from kinteach.robot import load_robot

    robot = load_robot(name)
    assert robot.held and not set(robot.held) & set(robot.joint_names)
    assert robot.mujoco().model.nv > robot.nq
    t, D, A = _hold_run(name)
    before = D[(t > 0.9) & (t < 1.0)].mean(axis=0)  # (h,) settled under gravity
    assert np.abs(D[t < 1.0]).max() < HOLD_TOL, np.abs(D[t < 1.0]).max()
    assert np.abs(D[(t > 1.0) & (t < 1.5)] - before).max() > 1e-4  # the push moved them
    assert np.abs(D[t > 2.5] - before).max() < RETURN_TOL, np.abs(D[t > 2.5] - before).max()
    assert A.max() < ARM_TOL_RAD, A.max()


def test_without_the_servo_the_fingers_fall_off_home() -> None:
    """The control: with the held joints' servos at zero gain panda's fingers slide off under
    the push and stay there (more than the hold bound from home at the end)."""
    t, D, _A = _hold_run("panda", servo=False)
    assert np.abs(D[t > 2.5]).max() > HOLD_TOL, np.abs(D[t > 2.5]).max()


def test_arm_robots_hold_nothing_and_torso_stays_locked() -> None:
    """ur5 has no joint below its arm; tiago's torso, head and wheels stay locked (not held)."""
    from kinteach.robot import load_robot

    assert not load_robot("ur5").held
    tiago = load_robot("tiago")
    for n in ("torso_lift_joint", "head_1_joint", "wheel_left_joint"):
        assert n in tiago.locked and n not in tiago.held
