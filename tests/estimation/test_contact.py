"""Contact chains, the threshold rule, point Jacobians, the force solve, and contact-link
detection on the simulated lwr4 for pushes on links 2-7."""

from __future__ import annotations

import numpy as np
import pytest
from lwr_sim import push

from kinteach.estimation import ForceEstimator, build_chain, contact_link, external_force
from kinteach.estimation.contact import noise_thresholds, point_jacobian

DT = 1e-3
FD_STEP = 1e-7  # rad: central differences of FK
FD_TOL = 1e-6  # m/rad: point Jacobian vs finite differences
FORCE_REL_TOL = 1e-3  # f from tau_e = J^T f: the 5 mm DLS damping biases by lambda^2/sigma^2
SOLVE_REL = 1e-9  # cofactor vs LU solve of the damped 3x3 system (cond <= 4e4): rounding ~1e-11


def _terms(lwr, q, qd=None):
    import pinocchio as pin

    qd = np.zeros(lwr.model.nv) if qd is None else qd
    pin.computeAllTerms(lwr.model, lwr.data, q, qd)
    pin.updateFramePlacements(lwr.model, lwr.data)


def test_chain_of_the_lwr_flange(lwr) -> None:
    """The flange chain runs A1..A7 with links link_1..link_7; each link ends at the next joint
    (0.2 m up its z axis, 0.19 m for link_5, 0 for link_6: A7 sits at the wrist point) and
    link_7 at the flange (0.078 m)."""
    chain = build_chain(lwr.model, lwr.robot.frame_id(lwr.model, "ee"))
    assert chain.links == tuple(f"link_{i}" for i in range(1, 8))
    assert chain.dofs == tuple(range(7))
    np.testing.assert_allclose(chain.offsets[:, 2], [0.2, 0.2, 0.2, 0.2, 0.19, 0.0, 0.078])


def test_threshold_rule_takes_the_last_joint_over_threshold(lwr) -> None:
    """The contact link is the one after the last joint whose |tau_e| exceeds its threshold;
    below every threshold there is no contact."""
    chain = build_chain(lwr.model, lwr.robot.frame_id(lwr.model, "ee"))
    thr = np.full(7, 0.1)
    assert contact_link(np.array([1.0, -2.0, 0.5, 0.3, 0.05, 0.0, 0.0]), thr, chain) == "link_4"
    assert contact_link(np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.2]), thr, chain) == "link_7"
    assert contact_link(np.full(7, 0.09), thr, chain) is None


def test_point_jacobian_matches_finite_differences(lwr) -> None:
    """J_C of a point fixed to link_4 equals d(point)/dq by central differences."""
    import pinocchio as pin

    model = lwr.model
    q = lwr.robot.home + 0.1
    _terms(lwr, q)
    j = model.getJointId("joint_a4")
    offset = np.array([0.06, -0.02, 0.13])
    J = point_jacobian(model, lwr.data, j, lwr.data.oMi[j].act(offset))
    d = model.createData()
    Jfd = np.zeros((3, model.nv))
    for i in range(model.nv):
        dq = np.zeros(model.nv)
        dq[i] = FD_STEP
        pin.forwardKinematics(model, d, q + dq)
        plus = d.oMi[j].act(offset)
        pin.forwardKinematics(model, d, q - dq)
        Jfd[:, i] = (plus - d.oMi[j].act(offset)) / (2 * FD_STEP)
    np.testing.assert_allclose(J, Jfd, atol=FD_TOL)


def test_external_force_inverts_the_jacobian_transpose(lwr) -> None:
    """f from tau_e = J_C^T f (damped LS) returns the force that made tau_e at the flange."""
    import pinocchio as pin

    q = lwr.robot.home
    _terms(lwr, q)
    fid = lwr.robot.frame_id(lwr.model, "ee")
    f = np.array([3.0, -12.0, 7.5])
    J = pin.getFrameJacobian(lwr.model, lwr.data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    est = external_force(lwr.model, lwr.data, "flange", lwr.data.oMf[fid].translation, J.T @ f)
    assert np.linalg.norm(est - f) <= FORCE_REL_TOL * np.linalg.norm(f)


def test_noise_thresholds_are_k_sigma_above_the_mean() -> None:
    """noise_thresholds = max(floor, |mean| + k std) per joint."""
    X = np.array([[0.0, 1.0], [0.2, 1.0], [0.4, 1.0]])
    expected = [0.2 + 2.0 * np.sqrt(0.08 / 3.0), 1.0]
    np.testing.assert_allclose(noise_thresholds(X, k=2.0, floor=0.01), expected, rtol=1e-12)


# Points on each link's surface (link frame, m) off its own joint axis; see robots/lwr4.
SURFACE = {
    "link_2": [0.06, 0.0, 0.10],
    "link_3": [0.06, 0.0, 0.10],
    "link_4": [0.06, 0.0, 0.10],
    "link_5": [0.055, 0.0, 0.095],
    "link_6": [0.06, 0.0, 0.0],
    "link_7": [0.04, 0.0, 0.04],
    "flange": [0.0, 0.0, 0.0],  # on the A7 axis: the hidden case the distal check resolves
}


@pytest.mark.parametrize("link", list(SURFACE))
def test_contact_link_detected_for_pushes_on_links_2_to_7(lwr, link) -> None:
    """A 20 N push on link k (normal to the lever arm of joint k) held for 0.3 s by the joint
    PD at home is attributed to link k (the flange to link_7)."""
    import mujoco
    import pinocchio as pin

    robot, model, data, mj, md = lwr.robot, lwr.model, lwr.data, lwr.mj, lwr.md
    Kp, Kd = robot.gains["joint_kp"], robot.gains["joint_kd"]
    est = ForceEstimator(model, DT, ["flange"])
    fid = model.getFrameId(link)
    j = model.frames[fid].parentJoint
    body = mj.link_body[link]
    mj.set_state(md, robot.home, np.zeros(model.nv))
    offset = np.array(SURFACE[link])
    result = None
    for _ in range(300):
        q, qd = mj.get_state(md)
        _terms(lwr, q, qd)
        tau = data.g + Kp * (robot.home - q) - Kd * qd
        result = est.step(q, qd, tau, data)
        p = data.oMf[fid].act(offset)
        J = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
        axis = J[3:, model.idx_vs[j]]
        lever = np.cross(axis, p - data.oMi[j].translation)
        direction = lever / np.linalg.norm(lever) if np.linalg.norm(lever) > 1e-6 else [0, 1, 0]
        md.xfrc_applied[:] = 0.0
        push(md, body, p, 20.0 * np.asarray(direction))
        mj.set_torque(md, tau)
        mujoco.mj_step(mj.model, md)
    expected = "link_7" if link == "flange" else link
    assert result.link == expected
    if link == "flange":
        assert np.linalg.norm(result.f_e) == pytest.approx(20.0, rel=0.01)


def test_force_from_torque_equals_the_numpy_formula() -> None:
    """force_from_torque's cofactor solve in Python floats gives np.linalg.solve's damped LS
    force and the residual norm, for well- and ill-conditioned J_C (sigma down to 1e-6 m)."""
    from kinteach.estimation.contact import FORCE_DAMPING, force_from_torque

    rng = np.random.default_rng(3)
    for k in range(300):
        U, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        V, _ = np.linalg.qr(rng.normal(size=(7, 7)))
        s = rng.uniform(0.05, 1.0, size=3)
        if k % 2:
            s[-1] = 10.0 ** -rng.uniform(1, 6)  # near-singular: the damping matters
        J_C = U @ np.diag(s) @ V[:3]  # (3, 7) m
        tau = rng.normal(size=7)
        A = J_C @ J_C.T + FORCE_DAMPING**2 * np.eye(3)
        f_ref = np.linalg.solve(A, J_C @ tau)
        f, res = force_from_torque(J_C, tau)
        scale = float(np.abs(f_ref).max())
        # cofactors vs LU: both backward stable; cond(A) <= (1 / 5e-3)^2 = 4e4 -> ~1e-11
        np.testing.assert_allclose(f, f_ref, rtol=0, atol=SOLVE_REL * scale)
        assert res == pytest.approx(np.linalg.norm(tau - J_C.T @ f_ref), rel=SOLVE_REL, abs=1e-12)
