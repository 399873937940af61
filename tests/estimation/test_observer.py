"""The generalized-momentum observer against hand-worked responses, the textbook form, and
MuJoCo pushing the lwr4."""

from __future__ import annotations

import numpy as np
import pytest
from lwr_sim import push

from kinteach.estimation import ForceEstimator, MomentumObserver

DT = 1e-3
F_EE = np.array([0.0, 20.0, 0.0])  # the 20 N end-effector push of the brief
HELD_REL_TOL = 0.01  # 1 % after 0.2 s with the arm held (asked for)
MOVING_REL_TOL = 0.05  # 5 % while the arm moves (asked for)
FORMS_TOL = 0.05  # Nm: (*) vs the Coriolis-matrix form; the latter's rectangle-rule integral
# of C^T qd is O(dt) off (measured <= 0.025 Nm on this motion, 0.002 Nm once settled)


class _Data:
    """A stand-in for pin.Data with a constant M and nle (and g, which the observer reads with
    them through ``data_views``)."""

    def __init__(self, M: np.ndarray, nle: np.ndarray) -> None:
        self.M, self.nle, self.g = M, nle, np.zeros_like(nle)


def test_first_order_step_response_by_hand() -> None:
    """On a unit-mass joint pushed by a constant tau_e, r_n = (1 - (1 - K dt)^n) tau_e exactly
    (the discrete first-order lag of the module docstring)."""
    import pinocchio as pin

    model = pin.Model()
    model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    K, tau_e = 100.0, 3.0
    obs = MomentumObserver(model, DT, K)
    data = _Data(np.eye(1), np.zeros(1))
    qd = np.zeros(1)
    for n in range(50):
        r = obs.step(np.zeros(1), qd, np.zeros(1), data)
        expected = (1.0 - (1.0 - K * DT) ** n) * tau_e
        assert r[0] == pytest.approx(expected, abs=1e-12)
        qd = qd + DT * tau_e  # semi-implicit Euler of M qdd = tau + tau_e, M = 1, tau = 0


def test_gain_outside_no_overshoot_range_is_refused() -> None:
    """K_O dt must lie in (0, 1) (monotone) unless overshoot is allowed, then in (0, 2)."""
    import pinocchio as pin

    model = pin.buildSampleModelManipulator()
    with pytest.raises(ValueError, match="K_O dt"):
        MomentumObserver(model, DT, 1500.0)
    MomentumObserver(model, DT, 1500.0, allow_overshoot=True)
    with pytest.raises(ValueError, match="K_O dt"):
        MomentumObserver(model, DT, 2500.0, allow_overshoot=True)


def _hold_and_push(lwr, steps: int, force_from: int, moving: bool, on_step=None) -> None:
    """Stiff joint PD at home (or tracking a 0.3 rad sine on A1, A2, A4) with F_EE at the flange
    from step ``force_from``; calls on_step(k, q, qd, tau, data)."""
    import mujoco
    import pinocchio as pin

    robot, model, data, mj, md = lwr.robot, lwr.model, lwr.data, lwr.mj, lwr.md
    Kp, Kd = robot.gains["joint_kp"], robot.gains["joint_kd"]
    fid = robot.frame_id(model, "ee")
    body = mj.link_body["flange"]
    q_home = robot.home.copy()
    mj.set_state(md, q_home, np.zeros(model.nv))
    amp = np.array([0.3, 0.3, 0.0, 0.3, 0.0, 0.0, 0.0]) if moving else np.zeros(model.nv)
    for k in range(steps):
        t = k * DT
        q_d = q_home + amp * np.sin(2.0 * t)
        qd_d = 2.0 * amp * np.cos(2.0 * t)
        q, qd = mj.get_state(md)
        pin.computeAllTerms(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        tau = data.g + Kp * (q_d - q) + Kd * (qd_d - qd)
        on_step(k, q, qd, tau, data)
        md.xfrc_applied[:] = 0.0
        if k >= force_from:
            push(md, body, data.oMf[fid].translation, F_EE)
        mj.set_torque(md, tau)
        mujoco.mj_step(mj.model, md)


def _tau_true(lwr) -> np.ndarray:
    import pinocchio as pin

    fid = lwr.robot.frame_id(lwr.model, "ee")
    J = pin.getFrameJacobian(lwr.model, lwr.data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    return J.T @ F_EE


def test_observer_recovers_20n_held_within_1_percent(lwr) -> None:
    """Arm held by the joint PD, 20 N on the flange: 0.2 s after the push starts, tau_e is
    within 1 % of J^T f and the estimated force within 1 % of 20 N, on the flange's link."""
    est = ForceEstimator(lwr.model, DT, ["flange"])
    out = {}

    def on_step(k, q, qd, tau, data):
        out["e"] = est.step(q, qd, tau, data)
        out["true"] = _tau_true(lwr)

    _hold_and_push(lwr, 301, 100, moving=False, on_step=on_step)
    e, true = out["e"], out["true"]
    assert np.linalg.norm(e.tau_e - true) <= HELD_REL_TOL * np.linalg.norm(true)
    assert np.linalg.norm(e.f_e - F_EE) <= HELD_REL_TOL * 20.0
    assert e.link == "link_7"


@pytest.mark.slow
def test_observer_within_5_percent_while_moving(lwr) -> None:
    """Arm swinging (0.3 rad, 2 rad/s on three joints, ~0.6 rad/s peaks) with 20 N on the
    flange: from 0.2 s after the push on, |tau_e - J^T f| <= 5 % |J^T f| at every step, and
    the observer reads < 0.05 Nm before the push (no false contact)."""
    est = ForceEstimator(lwr.model, DT, ["flange"])
    errs, before = [], []

    def on_step(k, q, qd, tau, data):
        e = est.step(q, qd, tau, data)
        if 300 <= k < 500:
            before.append(np.abs(e.tau_e).max())
        if k >= 700:
            true = _tau_true(lwr)
            errs.append(np.linalg.norm(e.tau_e - true) / np.linalg.norm(true))

    _hold_and_push(lwr, 1500, 500, moving=True, on_step=on_step)
    assert max(before) < 0.05
    assert max(errs) <= MOVING_REL_TOL


def test_incremental_form_matches_coriolis_matrix_form(lwr) -> None:
    """(*) equals the textbook r = K (p - p0 - int(tau + C^T qd - g + r)) with C from
    pin.computeCoriolisMatrix (an independent implementation) on the moving, pushed arm."""
    import pinocchio as pin

    model = lwr.model
    K = 100.0
    obs = MomentumObserver(model, DT, K)
    ref = {"r": np.zeros(model.nv), "I": np.zeros(model.nv), "p0": None}
    diffs = []
    d2 = model.createData()

    def on_step(k, q, qd, tau, data):
        r = obs.step(q, qd, tau, data).copy()
        M = pin.crba(model, d2, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, d2, q, qd)
        g = pin.computeGeneralizedGravity(model, d2, q)
        p = M @ qd
        if ref["p0"] is None:
            ref["p0"] = p
        else:
            ref["r"] = K * (p - ref["p0"] - ref["I"])
        ref["I"] = ref["I"] + DT * (tau + C.T @ qd - g + ref["r"])
        if k > 5:
            diffs.append(np.abs(r - ref["r"]).max())

    _hold_and_push(lwr, 400, 100, moving=True, on_step=on_step)
    assert max(diffs) < FORMS_TOL
