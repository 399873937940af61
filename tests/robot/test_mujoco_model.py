"""The MuJoCo model: joints mapped by name, state round trips, motors, obstacles, no
self-collision at home."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from kinteach.robot import load_robot


@dataclass(frozen=True)
class Ob:
    name: str
    shape: str
    pos: tuple
    size: tuple
    euler: tuple = (0.0, 0.0, 0.0)


def test_no_self_collision_at_home(shipped) -> None:
    """At the home configuration there is no contact at all (no obstacles): d.ncon == 0."""
    import mujoco

    mj = shipped.mujoco()
    d = mujoco.MjData(mj.model)
    mj.set_state(d, shipped.home, np.zeros(shipped.nq))
    assert d.ncon == 0


def test_joints_mapped_by_name(shipped) -> None:
    """q[i] lands in the MuJoCo joint named joint_names[i], whatever MuJoCo's own order, and
    get_state returns what set_state wrote; ctrl of motor i drives joint i with ctrlrange =
    +-effort."""
    import mujoco

    mj = shipped.mujoco()
    d = mujoco.MjData(mj.model)
    q = np.arange(shipped.nq) * 1e-2 + 0.01
    qd = -np.arange(shipped.nq) * 1e-3
    mj.set_state(d, q, qd)
    for i, name in enumerate(shipped.joint_names):
        jid = mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert d.qpos[mj.model.jnt_qposadr[jid]] == q[i]
        aid = mj.actuator_index[i]
        assert mj.model.actuator_trnid[aid, 0] == jid
        assert np.allclose(
            mj.model.actuator_ctrlrange[aid], [-shipped.tau_max[i], shipped.tau_max[i]]
        )
    q2, qd2 = mj.get_state(d)
    assert np.array_equal(q2, q) and np.array_equal(qd2, qd)
    mj.set_torque(d, np.ones(shipped.nq))
    assert np.array_equal(d.ctrl[mj.actuator_index], np.ones(shipped.nq))
    assert np.allclose(mj.model.dof_armature[mj.dof_index], shipped.armature)


def test_justin_orders_differ() -> None:
    """Pinocchio's order for justin19 differs from MuJoCo's (file) order, so the permutation
    is exercised: the arms are listed head, left, right by Pinocchio, right first in the file."""
    import mujoco

    r = load_robot("justin19")
    mj = r.mujoco()
    mj_order = [
        mujoco.mj_id2name(mj.model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(mj.model.njnt)
    ]
    mj_actuated = [n for n in mj_order if n not in r.passive_joints]
    assert list(r.joint_names) != mj_actuated and sorted(r.joint_names) == sorted(mj_actuated)
    assert not np.array_equal(mj.qpos_index, np.arange(r.nq))


def test_file_order_does_not_matter(tmp_path: Path, helpers) -> None:
    """The LWR with its joints written in reverse file order loads with the same joint order
    and the same forward kinematics (1e-12 m)."""
    import re

    text = load_robot("lwr4").urdf_text
    joints = re.findall(r"  <joint .*?</joint>\n", text, flags=re.S)
    body = text
    for j in joints:
        body = body.replace(j, "")
    body = body.replace("</robot>", "".join(reversed(joints)) + "</robot>")
    (tmp_path / "robot.urdf").write_text(body)
    (tmp_path / "robot.toml").write_text(
        (load_robot("lwr4").urdf_path.parent / "robot.toml").read_text()
    )
    a, b = load_robot("lwr4"), load_robot(str(tmp_path / "robot.urdf"))
    assert a.joint_names == b.joint_names and np.array_equal(a.home, b.home)
    qs = helpers.random_configs(a, 5)
    Ta, Tb = helpers.fk_mujoco(a, qs), helpers.fk_mujoco(b, qs)
    assert max(np.abs(Ta[k] - Tb[k]).max() for k in Ta) < 1e-12


def test_obstacles_compile_and_collide() -> None:
    """Obstacles of all four shapes compile as static geoms; a box placed on the LWR's elbow at
    home makes contact with it, one far away does not; euler is in degrees (xyz)."""
    import mujoco

    r = load_robot("lwr4")
    mj0 = r.mujoco()
    d0 = mujoco.MjData(mj0.model)
    mj0.set_state(d0, r.home, np.zeros(r.nq))
    elbow = d0.site_xpos[mj0.link_site["link_4"]].copy()
    obs = [
        Ob("post", "box", tuple(elbow), (0.05, 0.05, 0.05), (0.0, 0.0, 45.0)),
        Ob("ball", "sphere", (2.0, 0.0, 0.0), (0.1,)),
        Ob("pipe", "cylinder", (0.0, 2.0, 0.0), (0.05, 0.2), (90.0, 0.0, 0.0)),
        Ob("bar", "capsule", (0.0, -2.0, 0.0), (0.05, 0.2)),
    ]
    mj = r.mujoco(obs)
    d = mujoco.MjData(mj.model)
    mj.set_state(d, r.home, np.zeros(r.nq))
    assert set(mj.obstacle_geom) == {o.name for o in obs}
    assert np.allclose(d.geom_xpos[mj.obstacle_geom["post"]], elbow)
    R = d.geom_xmat[mj.obstacle_geom["post"]].reshape(3, 3)
    assert np.allclose(R[:, 0], [np.sqrt(0.5), np.sqrt(0.5), 0.0])
    touched = {int(c.geom[0]) for c in d.contact[: d.ncon]} | {
        int(c.geom[1]) for c in d.contact[: d.ncon]
    }
    assert mj.obstacle_geom["post"] in touched
    assert not touched & {mj.obstacle_geom[n] for n in ("ball", "pipe", "bar")}
    assert d.ncon > 0 and mj.model.body_weldid[mj.model.geom_bodyid[mj.obstacle_geom["post"]]] == 0


def test_bad_obstacle() -> None:
    """An obstacle with the wrong number of sizes is refused with its name in the message."""
    r = load_robot("lwr4")
    with pytest.raises(ValueError, match="post"):
        r.mujoco([Ob("post", "box", (0, 0, 0), (0.1,))])


def test_sites_at_link_origins_of_fused_links() -> None:
    """A link on a fixed joint (the LWR flange) has its own site at its origin, 0.078 m along
    link_7's z axis from the wrist point."""
    import mujoco

    r = load_robot("lwr4")
    mj = r.mujoco()
    d = mujoco.MjData(mj.model)
    mj.set_state(d, r.home, np.zeros(r.nq))
    w, f = d.site_xpos[mj.link_site["link_7"]], d.site_xpos[mj.link_site["flange"]]
    z7 = d.site_xmat[mj.link_site["link_7"]].reshape(3, 3)[:, 2]
    assert np.allclose(f - w, 0.078 * z7, atol=1e-12)


def test_joint_limits_in_radians(shipped) -> None:
    """MuJoCo's joint ranges equal the URDF limits in rad (MjSpec reads degrees by default)."""
    import mujoco

    mj = shipped.mujoco()
    ids = [mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in shipped.joint_names]
    assert np.allclose(mj.model.jnt_range[ids, 0], shipped.q_min)
    assert np.allclose(mj.model.jnt_range[ids, 1], shipped.q_max)
    assert np.all(mj.model.jnt_limited[ids] == 1)


# rad: PD + exact gravity compensation settles exponentially (0.05 rad -> ~1e-8 on the LWR); on
# justin19 the soft coupling constraint sags ~2.5e-4 rad under the chest's weight, so Pinocchio's
# gravity (exact coupling) is off by a little and the hold settles ~7e-6 rad from home
HOLD_TOL = 2e-5


def test_default_gains_hold_home(shipped) -> None:
    """The default joint PD gains plus Pinocchio gravity compensation bring MuJoCo from
    home + 0.05 rad back to home within 2 s at 1 ms steps (stable, the two models agree on g)."""
    import mujoco
    import pinocchio as pin

    model, data = shipped.pinocchio()
    mj = shipped.mujoco()
    d = mujoco.MjData(mj.model)
    kp, kd = shipped.gains["joint_kp"], shipped.gains["joint_kd"]
    mj.set_state(d, shipped.home + 0.05, np.zeros(shipped.nq))
    for _ in range(2000):
        q, qd = mj.get_state(d)
        tau = kp * (shipped.home - q) - kd * qd + pin.computeGeneralizedGravity(model, data, q)
        mj.set_torque(d, tau)
        mujoco.mj_step(mj.model, d)
    q, _ = mj.get_state(d)
    assert np.abs(q - shipped.home).max() < HOLD_TOL
