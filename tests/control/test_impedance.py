"""Cartesian impedance on the simulated lwr4: holds the reference, yields f / S to a push."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.control.impedance import STIFFNESS, CartesianImpedanceController
from kinteach.control.interface import ControllerContext
from kinteach.control.reference import CartesianReference

DT = 1e-3
HOLD_TOL_M = 1e-6  # no push: gravity compensated exactly, the frame stays on its reference
DISPLACEMENT_REL_TOL = 0.01  # asked ~10 %; measured 0.001 % after 6 s, ~1 % after 3.5 s (the
# slow null-space posture mode still settling); the static equilibrium is exactly f / S


def _run(sim, ctrl, steps, f, push_from):
    import mujoco
    import pinocchio as pin

    robot, model, data, mj, md = sim
    fid = robot.frame_id(model, "ee")
    body = mj.link_body["flange"]
    mj.set_state(md, robot.home, np.zeros(model.nv))
    ctrl.reset(0.0, robot.home, np.zeros(model.nv))
    X = []
    for k in range(steps):
        q, qd = mj.get_state(md)
        pin.computeAllTerms(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        tau = ctrl.step(k * DT, q, qd)
        p = data.oMf[fid].translation.copy()
        X.append(p)
        md.xfrc_applied[:] = 0.0
        if k >= push_from:  # at the flange point: xfrc acts at the CoM, add the moment
            md.xfrc_applied[body, :3] = f
            md.xfrc_applied[body, 3:] = np.cross(p - md.xipos[body], f)
        mj.set_torque(md, tau)
        mujoco.mj_step(mj.model, md)
    return np.array(X)


def _controller(sim):
    import pinocchio as pin

    robot, model, data, _mj, _md = sim
    fid = robot.frame_id(model, "ee")
    d0 = model.createData()
    pin.framesForwardKinematics(model, d0, robot.home)
    p0 = d0.oMf[fid].translation.copy()
    ref = CartesianReference(np.array([0.0, 1.0]), np.stack([p0, p0]))
    return CartesianImpedanceController(
        ControllerContext(model, data, robot, DT), "ee", fid, ref
    ), p0


def test_impedance_holds_the_reference_without_a_push(sim) -> None:
    """Without external force the frame stays at its (constant) reference."""
    ctrl, p0 = _controller(sim)
    X = _run(sim, ctrl, 300, np.zeros(3), 10**9)
    assert np.abs(X - p0).max() < HOLD_TOL_M


@pytest.mark.slow
def test_steady_push_displaces_the_frame_by_f_over_s(sim) -> None:
    """A steady 10 N push (x) settles at f / S = 50 mm (S = 200 N/m, [Saveriano2015] fn. 3):
    in static equilibrium the null-space term is projected out of the task."""
    ctrl, p0 = _controller(sim)
    f = np.array([10.0, 0.0, 0.0])
    X = _run(sim, ctrl, 6500, f, 500)
    d = X[-200:].mean(axis=0) - p0
    assert np.linalg.norm(d - f / STIFFNESS) <= DISPLACEMENT_REL_TOL * np.linalg.norm(f / STIFFNESS)


@pytest.mark.parametrize("orientation", ["lower", "pose"])
def test_orientation_below_the_position_leaves_no_position_error(tmp_path, orientation) -> None:
    """A 5-DoF arm (the LWR with A3 and A7 locked) holding its position with an orientation
    0.1 rad out of its reach: with the rotation in the position task's null space (``lower``)
    the frame settles on its reference (< 0.3 mm after 2 s; measured 0.07 mm, still settling
    in the slow posture mode); as one 6-D task (``pose``) the two springs split the difference
    and the frame ends millimetres off (> 3 mm; measured 7.8 mm)."""
    import mujoco
    import pinocchio as pin
    from test_ttc_controller import _five_dof_lwr

    robot = _five_dof_lwr(tmp_path)
    model, data = robot.pinocchio()
    mj = robot.mujoco(timestep=DT)
    md = mujoco.MjData(mj.model)
    fid = robot.frame_id(model, "ee")
    d0 = model.createData()
    pin.framesForwardKinematics(model, d0, robot.home)
    p0, R = d0.oMf[fid].translation.copy(), d0.oMf[fid].rotation.copy()
    ref = CartesianReference(np.array([0.0, 1.0]), np.stack([p0, p0]))
    R_ref = pin.exp3(np.array([0.1, 0.0, 0.0])) @ R
    ctrl = CartesianImpedanceController(ControllerContext(model, data, robot, DT), "ee", fid, ref,
                                        R_ref=R_ref, orientation=orientation)  # fmt: skip
    X = _run((robot, model, data, mj, md), ctrl, 2000, np.zeros(3), push_from=10**9)
    err = float(np.linalg.norm(X[-1] - p0))
    if orientation == "lower":
        assert err < 3e-4, err
    else:
        assert err > 3e-3, err
