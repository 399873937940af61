"""load_robot: shipped robots, unseen URDFs with --frame overrides, and bad inputs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.robot import available_robots, load_robot

TWO_LINK = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" velocity="2.0" effort="20"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="0.25 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.03" length="0.5"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="3.0" effort="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0"/><mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.007" iyz="0" izz="0.007"/></inertial>
    <visual><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.04 0.04"/></geometry></visual>
  </link>
</robot>
"""
POS_TOL = 1e-12  # m: a two-joint planar chain, exact up to rounding


def _write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_shipped_robots_load() -> None:
    """Both shipped robots load with the documented DoF, frames and a home within the limits."""
    assert {"lwr4", "justin19"} <= set(available_robots())
    lwr = load_robot("lwr4")
    assert lwr.nq == 7 and lwr.frames["ee"] == "flange" and lwr.frames["elbow"] == "link_4"
    justin = load_robot("justin19")
    assert justin.nq == 19
    for f in ("r_hand", "r_elbow", "l_hand", "l_elbow", "torso", "chest", "head", "pelvis"):
        assert justin.frames[f] in justin.links
    for r in (lwr, justin):
        assert np.all(r.q_min <= r.home) and np.all(r.home <= r.q_max)
        assert r.gains["joint_kp"].shape == (r.nq,) and np.all(r.gains["joint_kd"] > 0)


def test_lwr_home_tool_down_above_workspace() -> None:
    """At the LWR home the flange points straight down, about 0.2 m above the pick target
    p = [-0.6, 0.14, 0.027] m, and p itself is reached tool-down within the joint limits."""
    import pinocchio as pin

    r = load_robot("lwr4")
    model, data = r.pinocchio()
    pin.framesForwardKinematics(model, data, r.home)
    T = data.oMf[r.frame_id(model, "ee")]
    assert np.allclose(T.rotation[:, 2], [0, 0, -1], atol=1e-9)
    assert np.linalg.norm(T.translation[:2] - [-0.6, 0.14]) < 0.1
    q_p = np.radians([-13.13, 74.24, 0.0, -69.41, 0.0, 36.35, 0.0])  # robot.toml's comment
    pin.framesForwardKinematics(model, data, q_p)
    assert (
        np.linalg.norm(data.oMf[r.frame_id(model, "ee")].translation - [-0.6, 0.14, 0.027]) < 2e-3
    )
    assert np.all(np.abs(q_p) < r.q_max - np.radians(20))


def test_unseen_urdf_with_frame_override(tmp_path: Path) -> None:
    """A URDF kinteach has never seen loads with frames={"ee": "link2"}; its ee sits where the
    planar two-link formula puts it: [0.5 cos q1 + 0.4 cos(q1 + q2) ... ] (link2 origin)."""
    import pinocchio as pin

    r = load_robot(str(_write(tmp_path, TWO_LINK)), frames={"ee": "link2"})
    assert r.joint_names == ("j1", "j2") and r.frames == {"ee": "link2"}
    assert np.allclose(r.tau_max, [20, 10]) and np.allclose(r.v_max, [2, 3])
    assert np.allclose(r.armature, 0.01)  # DEFAULT_ARMATURE without robot.toml
    # no robot.toml: home is the default well-conditioned pose, not the stretched q = 0
    assert np.all(r.home >= r.q_min) and np.all(r.home <= r.q_max) and abs(r.home[1]) > 0.5
    model, data = r.pinocchio()
    q = np.array([0.3, -0.7])
    pin.framesForwardKinematics(model, data, q)
    p = data.oMf[r.frame_id(model, "ee")].translation
    assert np.allclose(p, [0.5 * np.cos(0.3), 0.5 * np.sin(0.3), 0.1], atol=POS_TOL)
    mj = r.mujoco()  # compiles; link1 and link2 have bodies and sites
    assert set(mj.link_site) == {"base", "link1", "link2"}


def _error(spec: str, frames: dict | None = None) -> str:
    with pytest.raises(InputError) as e:
        load_robot(spec, frames)
    return str(e.value)


def test_unknown_robot_lists_available() -> None:
    """An unknown robot name is an InputError listing the shipped robots."""
    msg = _error("nosuchbot")
    assert "nosuchbot" in msg and "lwr4" in msg and "justin19" in msg


def test_missing_file(tmp_path: Path) -> None:
    """A missing URDF path is an InputError naming the file."""
    p = tmp_path / "missing.urdf"
    assert str(p) in _error(str(p))


def test_unknown_link_lists_links(tmp_path: Path) -> None:
    """--frame ee=NOPE is an InputError naming the file, the link and the available links."""
    p = _write(tmp_path, TWO_LINK)
    msg = _error(str(p), {"ee": "nope"})
    assert str(p) in msg and "'nope'" in msg and "link2" in msg


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ('colour = "red"\n', "unknown key 'colour'"),
        ("[dynamics]\nstiction = 1.0\n", "dynamics.stiction"),
        ('[frames]\nee = "nope"\n', "'nope'"),
        ("[home]\nj9 = 0.1\n", "j9"),
        ("[home]\nj1 = 3.0\n", "outside the joint limits"),
        ("[dynamics]\narmature = -1.0\n", "armature"),
        ("[gains.joint_kp]\nj1 = 1.0\nj7 = 2.0\n", "j7"),
        ("name = [1\n", "not valid TOML"),
    ],
)
def test_bad_robot_toml(tmp_path: Path, toml: str, needle: str) -> None:
    """Each malformed robot.toml is an InputError naming robot.toml and the offending key."""
    p = _write(tmp_path, TWO_LINK)
    (tmp_path / "robot.toml").write_text(toml)
    msg = _error(str(p))
    assert str(tmp_path / "robot.toml") in msg and needle in msg


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        (
            '<cylinder radius="0.03" length="0.5"/>',
            '<capsule radius="0.03" length="0.5"/>',
            "capsule",
        ),
        ('<box size="0.4 0.04 0.04"/>', '<mesh filename="../../outside.stl"/>', "not found"),
        ('<box size="0.4 0.04 0.04"/>', '<mesh filename="package://arm/../../x.stl"/>', "arm"),
        ('<box size="0.4 0.04 0.04"/>', '<mesh filename="package://arm/none.stl"/>', "not found"),
        (
            'type="revolute">\n    <parent link="link1"/>',
            'type="floating">\n    <parent link="link1"/>',
            "floating",
        ),
        ('<child link="link2"/>', '<child link="link9"/>', "link9"),
        ('izz="0.02"', 'izz="0.5"', "implausible inertial"),
        ("</robot>", "", "not valid XML"),
    ],
)
def test_bad_urdf(tmp_path: Path, old: str, new: str, needle: str) -> None:
    """Each malformed URDF is an InputError naming the file and the problem."""
    assert old in TWO_LINK
    p = _write(tmp_path, TWO_LINK.replace(old, new, 1))
    msg = _error(str(p))
    assert str(p) in msg and needle in msg


def test_stl_mesh_inside_folder(tmp_path: Path) -> None:
    """An STL mesh named by a path relative to the URDF is read into the MuJoCo model (a 0.1 m
    tetrahedron)."""
    import struct

    tri = [
        ((0, 0, 0), (0.1, 0, 0), (0, 0.1, 0)),
        ((0, 0, 0), (0, 0.1, 0), (0, 0, 0.1)),
        ((0, 0, 0), (0, 0, 0.1), (0.1, 0, 0)),
        ((0.1, 0, 0), (0, 0, 0.1), (0, 0.1, 0)),
    ]
    (tmp_path / "meshes").mkdir()
    with open(tmp_path / "meshes" / "tet.stl", "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tri)))
        for t in tri:
            f.write(struct.pack("<12fH", 0, 0, 0, *[c for v in t for c in v], 0))
    text = TWO_LINK.replace('<box size="0.4 0.04 0.04"/>', '<mesh filename="meshes/tet.stl"/>')
    r = load_robot(str(_write(tmp_path, text)))
    mj = r.mujoco()
    assert mj.model.nmesh == 1


def test_import_is_light() -> None:
    """``import kinteach.robot`` loads neither pinocchio, mujoco nor yourdfpy."""
    code = (
        "import sys, kinteach.robot; "
        "print(sorted(m for m in ('pinocchio', 'mujoco', 'yourdfpy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_zero_limits_read_as_none(tmp_path: Path) -> None:
    """<limit velocity="0" effort="0"> (exporters' "unknown", as Kinova's URDF) on a moving
    joint is read as no limit and noted; a fixed joint's <limit> is ignored."""
    text = TWO_LINK.replace('velocity="3.0" effort="10"', 'velocity="0" effort="0"')
    text = text.replace(
        "</robot>",
        '<joint name="tool_j" type="fixed"><parent link="link2"/><child link="tool"/>'
        '<limit lower="0" upper="0" velocity="0" effort="0"/></joint><link name="tool"/></robot>',
    )
    r = load_robot(str(_write(tmp_path, text)), frames={"ee": "tool"})
    k = r.joint_names.index("j2")
    assert np.isinf(r.v_max[k]) and np.isinf(r.tau_max[k])
    assert any("'j2'" in n and "velocity=0" in n for n in r.notes)
    assert any("'j2'" in n and "effort=0" in n for n in r.notes)
    from kinteach.control.interface import default_joint_gains

    Kp, Kd = default_joint_gains(r, np.eye(2) * 0.5)
    assert np.all(np.isfinite(Kp)) and np.all(np.isfinite(Kd)) and np.all(Kp > 0)
