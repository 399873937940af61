"""Defaults for a URDF without robot.toml (kinteach.robot.defaults): ee at the tool link,
elbow mid-chain, a well-conditioned home inside the limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.robot import load_robot

CHAIN = """<robot name="c"><link name="base"/>{joints}
  <joint name="flange_joint" type="fixed"><parent link="l6"/><child link="flange"/>
    <origin xyz="0 0 0.05"/></joint><link name="flange"/>
  <joint name="tool_joint" type="fixed"><parent link="flange"/><child link="tool0"/>
    <origin xyz="0 0 0.1"/></joint><link name="tool0"/></robot>"""
J = """<joint name="j{i}" type="revolute"><parent link="{p}"/><child link="l{i}"/>
  <origin xyz="0 0 {z}"/><axis xyz="{ax}"/><limit lower="-2.5" upper="2.5" effort="50"
  velocity="2"/></joint>
  <link name="l{i}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia ixx="0.01"
  iyy="0.01" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>"""


def _arm(tmp_path: Path) -> Path:
    axes = ["0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0", "0 0 1"]
    joints = "".join(
        J.format(i=i + 1, p="base" if i == 0 else f"l{i}", z=0.3 if i else 0.1, ax=a)
        for i, a in enumerate(axes)
    )
    p = tmp_path / "c.urdf"
    p.write_text(CHAIN.format(joints=joints))
    return p


def test_frames_and_home(tmp_path: Path) -> None:
    """ee is tool0 (a tool word beats flange, both fixed below the last joint), elbow is the
    child of joint 3 of 6, and home lies inside the limits, better conditioned than q = 0."""
    import pinocchio as pin

    from kinteach.robot.defaults import home_condition

    r = load_robot(str(_arm(tmp_path)))
    assert r.frames == {"ee": "tool0", "elbow": "l3"}
    assert np.all(r.home > r.q_min) and np.all(r.home < r.q_max)
    model, _ = r.pinocchio()
    fid = model.getFrameId("tool0", pin.FrameType.BODY)
    assert home_condition(model, fid, r.home) < home_condition(model, fid, np.zeros(6)) / 10


def test_robot_toml_overrides(tmp_path: Path) -> None:
    """A robot.toml's [frames] and [home] win over the defaults."""
    p = _arm(tmp_path)
    (tmp_path / "robot.toml").write_text('[frames]\nee = "flange"\n[home]\nj2 = 0.5\n')
    r = load_robot(str(p))
    assert r.frames == {"ee": "flange"} and r.home[1] == 0.5 and r.home[0] == 0.0
