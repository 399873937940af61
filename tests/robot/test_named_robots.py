"""Named robots of example-robot-data load with kinteach's defaults, and Pinocchio, MuJoCo and
yourdfpy agree on them (arm joints actuated, the rest locked).

Skipped when example-robot-data is not installed (``pip install 'kinteach[robots]'``; CI has it).
"""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.robot import load_robot
from kinteach.robot.catalog import package_root

NAMED = {"panda": 7, "ur5": 6, "talos_left_arm": 6, "tiago": 7}  # name -> arm DoF
N_CONFIGS = 20
POS_TOL = 1e-9  # m, as for the shipped robots (tests/robot/test_kinematics_agree.py)
ROT_TOL = 1e-9
DYN_REL_TOL = 1e-9

pytestmark = pytest.mark.skipif(
    package_root() is None, reason="example-robot-data is not installed"
)


@pytest.fixture(scope="module", params=sorted(NAMED))
def named(request):
    return load_robot(request.param)


def test_loads_with_defaults(named) -> None:
    """A named robot loads with its arm's DoF, default ``ee`` and ``elbow`` frames, and a home
    pose strictly inside the limits whose ee Jacobian is well conditioned (not singular q = 0)."""
    import pinocchio as pin

    from kinteach.robot.defaults import home_condition
    from kinteach.robot.robot import HOME_MAX_CONDITION

    assert named.nq == NAMED[named.name]
    assert {"ee", "elbow"} <= set(named.frames)
    assert np.all(named.home > named.q_min) and np.all(named.home < named.q_max)
    model, _ = named.pinocchio()
    fid = model.getFrameId(named.frames["ee"], pin.FrameType.BODY)
    assert home_condition(model, fid, named.home) <= HOME_MAX_CONDITION
    assert home_condition(model, fid, np.zeros(named.nq)) > home_condition(model, fid, named.home)


def test_off_arm_joints_locked(named) -> None:
    """Joints off the arm (fingers, torso, head, wheels) are locked: fixed in the simulated
    URDF text, noted, and absent from q."""
    if named.name == "ur5":
        assert not named.locked
        return
    assert named.locked and not set(named.locked) & set(named.joint_names)
    for j in named.locked:
        assert named.urdf.joints[j].type == "fixed"
    assert any("locked" in n for n in named.notes)


def test_fk_every_link_three_libraries(named, helpers) -> None:
    """Every link's world pose is the same in Pinocchio, MuJoCo and yourdfpy over random
    configurations within the limits (position <= 1e-9 m, rotation entries <= 1e-9)."""
    h = helpers
    qs = h.random_configs(named, N_CONFIGS)
    pin_T, mj_T, ur_T = h.fk_pinocchio(named, qs), h.fk_mujoco(named, qs), h.fk_yourdfpy(named, qs)
    for other in (mj_T, ur_T):
        dp = max(np.abs(pin_T[k][:, :3, 3] - other[k][:, :3, 3]).max() for k in pin_T)
        dR = max(np.abs(pin_T[k][:, :3, :3] - other[k][:, :3, :3]).max() for k in pin_T)
        assert dp <= POS_TOL and dR <= ROT_TOL, (dp, dR)


def test_mass_matrix_and_gravity_agree(named, helpers) -> None:
    """MuJoCo's mass matrix and gravity torque (reduced by the coupling G) equal Pinocchio's to
    1e-9 relative over random configurations."""
    import mujoco
    import pinocchio as pin

    model, data = named.pinocchio()
    dyn = named.dynamics()
    mj = named.mujoco()
    md = mujoco.MjData(mj.model)
    worst_M = worst_g = 0.0
    for q in helpers.random_configs(named, 10, seed=1):
        mj.set_state(md, q, np.zeros(named.nq))
        M_mj = np.zeros((mj.model.nv, mj.model.nv))
        mujoco.mj_fullM(mj.model, md, M_mj)
        G = mj.coupling()  # (nv_mj, nq)
        M_mj, g_mj = G.T @ M_mj @ G, G.T @ md.qfrc_bias
        M_pin = dyn.mass_matrix(q)
        g_pin = pin.computeGeneralizedGravity(model, data, q)
        worst_M = max(worst_M, np.abs(M_mj - M_pin).max() / np.abs(M_pin).max())
        worst_g = max(worst_g, np.abs(g_mj - g_pin).max() / max(np.abs(g_pin).max(), 1.0))
    assert worst_M <= DYN_REL_TOL and worst_g <= DYN_REL_TOL, (worst_M, worst_g)


def test_frame_override() -> None:
    """``--frame ee=LINK`` overrides a named robot's default ee."""
    r = load_robot("panda", frames={"ee": "panda_link8"})
    assert r.frames["ee"] == "panda_link8" and r.frames["elbow"] == "panda_link4"
