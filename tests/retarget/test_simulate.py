"""Marker control on the floating-base model: spring law and the FK round trip."""

from __future__ import annotations

import numpy as np
from retarget_helpers import IDENTITY, fk_markers, smooth_joint_path

from kinteach.retarget.simulate import MarkerSprings, retarget

ROUND_TRIP_M = 0.01  # m: the bound on every marker in steady state
TRANSIENT_S = 0.5  # s: the short initial transient excluded from the bound
FD_STEP = 1e-6  # rad / m, finite-difference step
FD_TOL = 1e-4  # relative, central differences of a quadratic potential


def test_fk_markers_retarget_back_to_the_same_motion(justin, mapping) -> None:
    """Markers made by the robot's own FK along a smooth joint path retarget back: every robot
    point within 1 cm of its marker after 0.5 s, and the fixed-base frames follow them too."""
    t = np.arange(0.0, 3.0, 0.01)
    Q = smooth_joint_path(justin, t)
    res = retarget(justin, fk_markers(justin, mapping, t, Q), mapping)
    steady = t > TRANSIENT_S
    assert res.errors[steady].max() < ROUND_TRIP_M
    # the base stays where the markers' robot stands, so fixed-base FK reproduces the markers
    assert np.abs(res.base_pos).max() < ROUND_TRIP_M
    again = fk_markers(justin, mapping, t, res.q)
    assert (
        np.linalg.norm(again.positions - res.marker_pos, axis=-1)[steady].max() < 2 * ROUND_TRIP_M
    )


def test_generalized_force_is_minus_the_potential_gradient(justin, mapping) -> None:
    """At rest, tau = sum J_i^T K_i (m_i - p_i) + posture + base terms equals minus the gradient
    of V = sum K_i |m_i - p_i|^2 / 2 + k_p |q_home - q|^2 / 2 + k_b |log R_base|^2 / 2,
    checked by central differences over all 25 DoFs."""
    import mujoco

    from kinteach.retarget.model import build_floating_model

    fm = build_floating_model(justin, {s.marker: (s.link, s.offset) for s in mapping.springs}, 1.0)
    springs = MarkerSprings(fm, mapping, justin.home)
    data = mujoco.MjData(fm.model)
    rng = np.random.default_rng(3)
    q0 = justin.home + rng.uniform(-0.2, 0.2, justin.nq)
    quat = np.array([0.99, 0.05, -0.08, 0.1])
    fm.set_joints(data, q0, np.array([0.02, -0.01, 0.03]), quat / np.linalg.norm(quat))
    mujoco.mj_fwdPosition(fm.model, data)  # the Jacobians need com-based quantities too
    m = data.site_xpos[springs.sites] + rng.uniform(-0.05, 0.05, (len(springs.sites), 3))
    zero = np.zeros_like(m)
    tau = springs.generalized_force(data, m, zero)

    def V(qpos: np.ndarray) -> float:
        data.qpos[:] = qpos
        mujoco.mj_kinematics(fm.model, data)
        e = m - data.site_xpos[springs.sites]
        r = np.zeros(3)
        mujoco.mju_quat2Vel(r, data.qpos[3:7], 1.0)
        dq = justin.home - data.qpos[fm.qpos_index]
        return 0.5 * float(np.sum(springs.K * e**2) + springs.k_p * dq @ dq + springs.k_b * r @ r)

    qpos0 = data.qpos.copy()
    grad = np.empty(fm.model.nv)
    for i in range(fm.model.nv):
        v = np.zeros(fm.model.nv)
        v[i] = FD_STEP
        qp, qm = qpos0.copy(), qpos0.copy()
        mujoco.mj_integratePos(fm.model, qp, v, 1.0)
        mujoco.mj_integratePos(fm.model, qm, -v, 1.0)
        grad[i] = (V(qp) - V(qm)) / (2 * FD_STEP)
    np.testing.assert_allclose(tau, -grad, rtol=FD_TOL, atol=FD_TOL * np.abs(tau).max())


def test_output_is_sampled_at_the_marker_times(justin, mapping) -> None:
    """Irregular marker times come back unchanged, and the first sample is settled at home's
    markers (zero error when the markers are the home pose's points)."""
    t = np.array([0.0, 0.013, 0.02, 0.051, 0.09])
    Q = np.tile(justin.home, (t.size, 1))
    res = retarget(justin, fk_markers(justin, mapping, t, Q), mapping)
    np.testing.assert_array_equal(res.t, t)
    assert res.errors.max() < 1e-3
    np.testing.assert_allclose(res.base_quat[-1], IDENTITY, atol=1e-4)
