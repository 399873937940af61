"""Teacher forces at offset points: MuJoCo's generalized force equals J^T F from Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.sim.forces import ForceApplier

GEN_FORCE_TOL_NM = 1e-9  # both are exact rigid-body formulas: agreement to rounding
POINT_TOL_M = 1e-12


class _F:
    def __init__(self, frame: str, offset, force) -> None:
        self.frame = frame
        self.point_offset = np.asarray(offset, float)
        self.force = np.asarray(force, float)


@pytest.mark.parametrize(
    ("frame", "offset", "force"),
    [
        ("ee", [0.0, 0.0, 0.0], [0.0, 0.0, -20.0]),
        ("ee", [0.05, -0.02, 0.1], [3.0, -7.0, 11.0]),
        ("elbow", [0.0, 0.1, 0.15], [0.0, 55.0, 0.0]),
    ],
)
def test_offset_force_gives_point_jacobian_transpose_force(frame, offset, force) -> None:
    """qfrc of xfrc_applied (force + r x F at the CoM) equals J_p^T F, J_p the point Jacobian."""
    import mujoco
    import pinocchio as pin

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    mj = robot.mujoco()
    d = mujoco.MjData(mj.model)
    rng = np.random.default_rng(1)
    q = np.clip(robot.home + 0.3 * rng.standard_normal(robot.nq), robot.q_min, robot.q_max)
    mj.set_state(d, q, np.zeros(robot.nq))
    mujoco.mj_forward(mj.model, d)
    base = d.qfrc_smooth[mj.dof_index].copy()

    link = robot.link(frame)
    applier = ForceApplier({frame: mj.link_body[link]}, {frame: mj.link_site[link]})
    applied = applier.apply(d, [_F(frame, offset, force)])
    mujoco.mj_forward(mj.model, d)
    qfrc = d.qfrc_smooth[mj.dof_index] - base  # (nv,) generalized force of the wrench

    fid = robot.frame_id(model, frame)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    M = data.oMf[fid]
    p = M.translation + M.rotation @ np.asarray(offset)  # (3,) world point
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)  # (6, nv) at the origin
    r = p - M.translation
    Jp = J[:3] - np.cross(r, J[3:].T).T  # (3, nv): v_p = v_o + w x r
    expected = Jp.T @ np.asarray(force)
    np.testing.assert_allclose(qfrc, expected, atol=GEN_FORCE_TOL_NM)
    np.testing.assert_allclose(applied[0].point, p, atol=POINT_TOL_M)


def test_forces_are_cleared_the_next_step() -> None:
    """A force applied in one step and absent in the next leaves xfrc_applied at zero."""
    import mujoco

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    mj = robot.mujoco()
    d = mujoco.MjData(mj.model)
    mujoco.mj_forward(mj.model, d)
    link = robot.link("ee")
    applier = ForceApplier({"ee": mj.link_body[link]}, {"ee": mj.link_site[link]})
    applier.apply(d, [_F("ee", [0.0, 0.0, 0.1], [1.0, 2.0, 3.0])])
    assert np.any(d.xfrc_applied != 0.0)
    assert applier.apply(d, []) == []
    assert not np.any(d.xfrc_applied)


def _frozen_force(frame: str, offset, force) -> _F:
    f = _F(frame, offset, force)
    f.point_offset.flags.writeable = False
    f.force.flags.writeable = False
    return f


def test_repeated_read_only_force_matches_a_fresh_one() -> None:
    """A read-only force handed in again (cached scalars) writes the same xfrc_applied as a new
    writeable one at the same state; two forces on one body add up; the log views agree."""
    import mujoco

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    mj = robot.mujoco()
    d = mujoco.MjData(mj.model)
    mujoco.mj_forward(mj.model, d)
    link = robot.link("ee")
    frames = ({"ee": mj.link_body[link]}, {"ee": mj.link_site[link]})
    cached, fresh = ForceApplier(*frames), ForceApplier(*frames)
    a = _frozen_force("ee", [0.0, 0.02, 0.1], [1.0, -2.0, 3.0])
    b = _frozen_force("ee", [0.0, 0.0, 0.0], [0.0, 0.0, -20.0])
    for _ in range(3):  # the 2nd and 3rd calls read a and b from the cache
        cached.write(d, [a, b])
        got = d.xfrc_applied.copy()
        views = (cached.applied(), cached.applied_dicts(), cached.norms())
        fresh.write(
            d, [_F("ee", [0.0, 0.02, 0.1], [1.0, -2.0, 3.0]), _F("ee", [0, 0, 0], [0, 0, -20])]
        )
        np.testing.assert_array_equal(got, d.xfrc_applied)
    applied, dicts, norms = views
    assert dicts == [p.as_dict() for p in applied]
    assert norms == pytest.approx({"ee": float(np.linalg.norm([1.0, -2.0, -17.0]))}, abs=1e-12)
    np.testing.assert_allclose(got[mj.link_body[link], :3], [1.0, -2.0, -17.0], atol=1e-12)
