"""The momentum observer and contact force on justin19 (coupled torso: Robot.dynamics())."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.estimation import ForceEstimator

DT = 1e-3
F_HAND = np.array([0.0, 0.0, -20.0])  # a constant 20 N push on the right hand [N, world]
HELD_REL_TOL = 0.01  # 1 % after 0.2 s with the robot held (issue 3's observer requirement)


@pytest.mark.slow
def test_observer_recovers_a_hand_force_held_within_1_percent() -> None:
    """justin19 held at home by its joint PD + gravity, 20 N on r_hand from t = 0.1 s: 0.2 s
    later the observer's tau_e is within 1 % of J^T f (J the reduced (3, nv) frame Jacobian of
    the coupled model) and the contact force within 1 % of f; the contact is on the right arm.
    M and nle come from Robot.dynamics() (Pinocchio 4.1's crba is wrong on the mimic joint)."""
    import mujoco
    import pinocchio as pin

    from kinteach.robot import load_robot

    robot = load_robot("justin19")
    model, data = robot.pinocchio()
    dyn = robot.dynamics()
    mj = robot.mujoco(timestep=DT)
    md = mujoco.MjData(mj.model)
    fid = robot.frame_id(model, "r_hand")
    link = robot.frames.get("r_hand", "r_hand")
    body, site = mj.link_body[link], mj.link_site[link]
    Kp, Kd = robot.gains["joint_kp"], robot.gains["joint_kd"]
    q_home = robot.home.copy()
    mj.set_state(md, q_home, np.zeros(model.nv))
    mujoco.mj_forward(mj.model, md)
    est = ForceEstimator(model, DT, ["r_hand", "l_hand", "head_link_2"])
    e = None
    for k in range(301):
        mujoco.mj_step1(mj.model, md)  # kinematics of the state being controlled
        q, qd = mj.get_state(md)
        dyn.compute_all_terms(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        tau = data.g + Kp * (q_home - q) - Kd * qd
        e = est.step(q, qd, tau, data)
        md.xfrc_applied[:] = 0.0
        if k >= 100:  # the force at the frame's point, with the moment of its CoM offset
            p = md.site_xpos[site]
            md.xfrc_applied[body, :3] = F_HAND
            md.xfrc_applied[body, 3:] = np.cross(p - md.xipos[body], F_HAND)
        mj.set_torque(md, tau)
        mujoco.mj_step2(mj.model, md)
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]  # (3, nv)
    true = J.T @ F_HAND  # (nv,)
    assert np.linalg.norm(e.tau_e - true) <= HELD_REL_TOL * np.linalg.norm(true)
    assert np.linalg.norm(e.f_e - F_HAND) <= HELD_REL_TOL * np.linalg.norm(F_HAND)
    assert e.chain == "r_hand" and e.link is not None and e.link.startswith("r_")
