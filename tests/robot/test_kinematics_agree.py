"""Pinocchio, MuJoCo (kinteach's MjSpec build) and yourdfpy agree on the shipped robots."""

from __future__ import annotations

import numpy as np

N_CONFIGS = 50
POS_TOL = 1e-9  # m: three float64 chains of ~10 transforms agree to ~1e-15; 1e-9 leaves margin
ROT_TOL = 1e-9  # max |R_a - R_b| entry
DYN_REL_TOL = 1e-9  # relative: same inertias, same armature, different recursions


def _max_errors(a: dict, b: dict) -> tuple[float, float]:
    dp = max(np.abs(a[k][:, :3, 3] - b[k][:, :3, 3]).max() for k in a)
    dR = max(np.abs(a[k][:, :3, :3] - b[k][:, :3, :3]).max() for k in a)
    return float(dp), float(dR)


def test_fk_every_link_three_libraries(shipped, helpers) -> None:
    """Every URDF link's world pose is the same in Pinocchio, MuJoCo and yourdfpy over 50
    random configurations within the limits (position <= 1e-9 m, rotation entries <= 1e-9)."""
    h = helpers
    qs = h.random_configs(shipped, N_CONFIGS)
    pin_T, mj_T, ur_T = (
        h.fk_pinocchio(shipped, qs),
        h.fk_mujoco(shipped, qs),
        h.fk_yourdfpy(shipped, qs),
    )
    assert set(pin_T) == set(mj_T) == set(ur_T) == set(shipped.links)
    for other in (mj_T, ur_T):
        dp, dR = _max_errors(pin_T, other)
        assert dp <= POS_TOL and dR <= ROT_TOL, (dp, dR)


def test_mass_matrix_and_gravity_agree(shipped, helpers) -> None:
    """MuJoCo's mj_fullM reduced by the coupling G (G^T M_mj G) equals the joint-space mass
    matrix (Pinocchio's crba, through Robot.dynamics() where mimic joints make Pinocchio's own
    crba wrong; both with armature), and G^T qfrc_bias at zero velocity equals Pinocchio's
    computeGeneralizedGravity, to 1e-9 relative, over random configurations."""
    import mujoco
    import pinocchio as pin

    model, data = shipped.pinocchio()
    dyn = shipped.dynamics()
    mj = shipped.mujoco()
    md = mujoco.MjData(mj.model)
    assert np.allclose(model.armature, shipped.armature) and np.all(shipped.armature > 0)
    worst_M = worst_g = 0.0
    for q in helpers.random_configs(shipped, 20, seed=1):
        mj.set_state(md, q, np.zeros(shipped.nq))
        M_mj = np.zeros((mj.model.nv, mj.model.nv))
        mujoco.mj_fullM(mj.model, md, M_mj)
        G = mj.coupling()  # (nv_mj, nq): d qvel_mj / d qd
        M_mj = G.T @ M_mj @ G  # (nq, nq)
        g_mj = G.T @ md.qfrc_bias  # (nq,)
        M_pin = dyn.mass_matrix(q)  # (nq, nq)
        g_pin = pin.computeGeneralizedGravity(model, data, q)
        worst_M = max(worst_M, np.abs(M_mj - M_pin).max() / np.abs(M_pin).max())
        worst_g = max(worst_g, np.abs(g_mj - g_pin).max() / max(np.abs(g_pin).max(), 1.0))
    assert worst_M <= DYN_REL_TOL and worst_g <= DYN_REL_TOL, (worst_M, worst_g)
