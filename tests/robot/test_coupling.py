"""justin19's passive torso joint q4 = -(q2 + q3): the chest stays level in every loader, the
coupled dynamics are exact, and MuJoCo's (soft) coupling constraint holds under load."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.robot import load_robot

N_CONFIGS = 50
LEVEL_TOL = 1e-9  # max |R_chest - Rz(q1)| entry: float64 chains of ~6 transforms, ~1e-15
DYN_TOL = 1e-9  # relative: expanded-model projection vs independent recursions
FD_STEP = 1e-6  # rad, central differences of M along qd
FD_TOL = 1e-6  # relative: central-difference error ~ h^2 * |d3M| plus rounding ~1e-16 / h
SAG_TOL = (
    1e-3  # rad: MuJoCo's equality constraint is soft; measured 2.5e-4 under the chest's weight
)
HOLD_POS_TOL = 1e-4  # rad: hold of home from rest (measured ~7e-6, see test_mujoco_model)
PUSH_N = 55.0  # N: [Lee2011] VI, a step through a 2nd-order 1 Hz filter at the right elbow
DT = 0.001


@pytest.fixture(scope="module")
def justin():
    return load_robot("justin19")


def _Rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_coordinates_are_the_actuated_joints(justin) -> None:
    """The passive joints own no coordinate: Pinocchio nq = nv = 19 = len(joint_names), the
    two mimic joints are listed as passive, and MuJoCo has no motor on them."""
    import mujoco

    model, _ = justin.pinocchio()
    assert model.nq == model.nv == justin.nq == 19
    assert justin.passive_joints == ("torso_joint_4a", "torso_joint_4b")
    assert not set(justin.passive_joints) & set(justin.joint_names)
    mj = justin.mujoco()
    assert mj.model.nu == 19 and mj.model.nv == 21 and mj.model.neq == 2
    driven = {int(mj.model.actuator_trnid[a, 0]) for a in range(mj.model.nu)}
    for n in justin.passive_joints:
        assert mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_JOINT, n) not in driven


def test_chest_level_in_all_loaders(justin, helpers) -> None:
    """Over 50 random configurations within the limits the chest's world orientation is
    Rz(q1) (level: only the torso pan turns it) in Pinocchio, MuJoCo (after set_state) and
    yourdfpy, to 1e-9."""
    qs = helpers.random_configs(justin, N_CONFIGS, seed=3)
    i1 = justin.joint_names.index("torso_joint_1")
    for fk in (helpers.fk_pinocchio, helpers.fk_mujoco, helpers.fk_yourdfpy):
        T = fk(justin, qs)["chest"]  # (n, 4, 4)
        err = max(np.abs(T[k, :3, :3] - _Rz(q[i1])).max() for k, q in enumerate(qs))
        assert err <= LEVEL_TOL, (fk.__name__, err)


def test_set_state_sets_passive_joints_exactly(justin) -> None:
    """set_state writes q4a = -q2, q4b = -q3 (and their velocities) exactly; coupling() maps
    qd to MuJoCo's qvel (qvel = G qd)."""
    import mujoco

    mj = justin.mujoco()
    d = mujoco.MjData(mj.model)
    rng = np.random.default_rng(5)
    q, qd = rng.uniform(justin.q_min, justin.q_max), rng.normal(size=justin.nq)
    mj.set_state(d, q, qd)
    i2, i3 = (justin.joint_names.index(n) for n in ("torso_joint_2", "torso_joint_3"))
    for name, i in (("torso_joint_4a", i2), ("torso_joint_4b", i3)):
        j = mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert d.qpos[mj.model.jnt_qposadr[j]] == -q[i]
        assert d.qvel[mj.model.jnt_dofadr[j]] == -qd[i]
    assert np.array_equal(d.qvel, mj.coupling() @ qd)


def test_pinocchio_mimic_terms_match_coupled_dynamics(justin) -> None:
    """On the mimic model Pinocchio's rnea, nonLinearEffects, gravity and frame Jacobians equal
    the expanded model reduced by G (Robot.dynamics()); compute_all_terms fills M, nle and g
    with the same values."""
    import pinocchio as pin

    model, data = justin.pinocchio()
    dyn = justin.dynamics()
    fid = justin.frame_id(model, "r_hand")
    fid_full = dyn.model.getFrameId("r_hand", pin.FrameType.BODY)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v, a = rng.uniform(justin.q_min, justin.q_max), rng.normal(size=19), rng.normal(size=19)
        M = dyn.mass_matrix(q)
        scale = np.abs(M).max()
        tau = pin.rnea(model, data, q, v, a)
        assert np.abs(tau - (M @ a + dyn.nonlinear_effects(q, v))).max() <= DYN_TOL * scale * 10
        nle = pin.nonLinearEffects(model, data, q, v)
        assert np.allclose(nle, dyn.nonlinear_effects(q, v), rtol=0, atol=DYN_TOL * scale * 10)
        g = pin.computeGeneralizedGravity(model, data, q)
        assert np.allclose(g, dyn.gravity(q), rtol=0, atol=DYN_TOL * max(np.abs(g).max(), 1.0))
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)  # (6, 19)
        qf, _ = dyn.full(q)
        Jf = pin.computeFrameJacobian(dyn.model, dyn.data, qf, fid_full, pin.LOCAL_WORLD_ALIGNED)
        assert np.abs(J - Jf @ dyn.G).max() <= DYN_TOL
        dyn.compute_all_terms(model, data, q, v)
        # computeAllTerms on the expanded model vs crba: the same recursion up to rounding
        assert np.allclose(data.M, M, rtol=0, atol=DYN_TOL * scale)
        assert np.allclose(data.nle, nle, rtol=0, atol=DYN_TOL * scale)
        assert np.allclose(data.g, g, rtol=0, atol=DYN_TOL * max(np.abs(g).max(), 1.0))


def test_coriolis_matrix_properties(justin) -> None:
    """The coupled Coriolis matrix satisfies C qd + g = nle and dM/dt - 2 C is skew-symmetric
    (dM/dt by central differences of M along qd)."""
    dyn = justin.dynamics()
    rng = np.random.default_rng(11)
    q, v = rng.uniform(justin.q_min, justin.q_max), rng.normal(size=19)
    C = dyn.coriolis(q, v)  # (19, 19)
    assert np.allclose(C @ v + dyn.gravity(q), dyn.nonlinear_effects(q, v), atol=1e-10)
    Md = (dyn.mass_matrix(q + FD_STEP * v) - dyn.mass_matrix(q - FD_STEP * v)) / (2 * FD_STEP)
    S = Md - 2 * C
    assert np.abs(S + S.T).max() <= FD_TOL * np.abs(Md).max()


def _hold(justin, push_n: float, T: float = 2.0) -> tuple[float, float]:
    """(max chest tilt from level (rad), final max |q - home| (rad)) of a PD + Pinocchio gravity
    hold of home in MuJoCo, with an optional -y force at the right elbow ([Lee2011] VI profile)."""
    import mujoco
    import pinocchio as pin

    model, data = justin.pinocchio()
    mj = justin.mujoco(timestep=DT)
    d = mujoco.MjData(mj.model)
    kp, kd = justin.gains["joint_kp"], justin.gains["joint_kd"]
    chest, elbow = mj.link_site["chest"], mj.link_body[justin.link("r_elbow")]
    mj.set_state(d, justin.home, np.zeros(justin.nq))
    w = 2 * np.pi * 1.0  # rad/s, 1 Hz critically damped 2nd-order step response
    tilt = 0.0
    for k in range(int(round(T / DT))):
        q, qd = mj.get_state(d)
        mj.set_torque(
            d, kp * (justin.home - q) - kd * qd + pin.computeGeneralizedGravity(model, data, q)
        )
        t = k * DT
        d.xfrc_applied[elbow, :3] = [0.0, -push_n * (1 - np.exp(-w * t) * (1 + w * t)), 0.0]
        mujoco.mj_step(mj.model, d)
        tilt = max(tilt, float(np.arccos(np.clip(d.site_xmat[chest][8], -1.0, 1.0))))
    q, _ = mj.get_state(d)
    return tilt, float(np.abs(q - justin.home).max())


@pytest.mark.slow
def test_hold_keeps_chest_level(justin) -> None:
    """A 2 s MuJoCo hold of home with the default PD gains and Pinocchio gravity compensation
    keeps the chest level within 1e-3 rad (the coupling constraint is soft) and stays at home."""
    tilt, dq = _hold(justin, 0.0)
    assert tilt <= SAG_TOL and dq <= HOLD_POS_TOL, (tilt, dq)


@pytest.mark.slow
def test_elbow_push_keeps_chest_level(justin) -> None:
    """Under a 55 N push at the right elbow the chest still stays level within 1e-3 rad."""
    tilt, _ = _hold(justin, PUSH_N)
    assert tilt <= SAG_TOL, tilt
