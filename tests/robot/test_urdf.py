"""kinteach.robot.urdf: what a small URDF parses to, and the errors of malformed ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.robot.urdf import INERTIA_ROUNDING_KGM2, JOINT_TYPES, read_urdf, rpy_matrix

URDF = """<robot name="toy">
  <material name="blue"><color rgba="0 0 1 1"/></material>
  <link name="base">
    <visual><geometry><box size="0.2 0.3 0.1"/></geometry><material name="blue"/></visual>
  </link>
  <link name="arm">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.025" iyz="0" izz="0.01"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.25" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.5"/></geometry>
    </collision>
  </link>
  <link name="hand"><visual><geometry><sphere radius="0.05"/></geometry>
    <material name="red"><color rgba="1 0 0 0.5"/></material></visual></link>
  <link name="finger"/>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/>
    <axis xyz="0 0 2"/>
    <limit lower="-1.5" upper="2.0" velocity="1.2" effort="80"/>
    <dynamics damping="0.7"/>
  </joint>
  <joint name="wrist" type="continuous">
    <parent link="arm"/><child link="hand"/>
    <origin xyz="0 0 0.5"/>
    <axis xyz="1 0 0"/>
    <limit velocity="0" effort="5"/>
  </joint>
  <joint name="grip" type="prismatic">
    <parent link="hand"/><child link="finger"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="20"/>
    <mimic joint="wrist" multiplier="0.5" offset="0.01"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="hand"/><child link="tool"/>
    <limit lower="0" upper="0" velocity="0" effort="0"/>
  </joint>
</robot>"""


def parse(text: str, tmp_path: Path):
    path = tmp_path / "toy.urdf"
    path.write_text(text)
    return read_urdf(path)


def test_a_small_urdf_reads_as_written(tmp_path: Path) -> None:
    """Tree, joint types, unit axes, limits (inf where absent or 0), damping, mimic, origins,
    inertials, shapes and colours are what the file says."""
    u = parse(URDF, tmp_path)
    assert (u.name, u.root) == ("toy", "base")
    assert list(u.joints) == ["shoulder", "wrist", "grip", "flange"]  # file order
    assert [j.name for j in u.moving_joints()] == ["shoulder", "wrist", "grip"]
    assert [j.name for j in u.child_joints("hand")] == ["grip", "flange"]
    sh = u.joints["shoulder"]
    assert (sh.type, sh.parent, sh.child) == ("revolute", "base", "arm")
    np.testing.assert_array_equal(sh.axis, [0.0, 0.0, 1.0])  # normalised
    assert (sh.lower, sh.upper, sh.velocity, sh.effort, sh.damping) == (-1.5, 2.0, 1.2, 80.0, 0.7)
    np.testing.assert_allclose(sh.T_parent_joint[:3, :3], rpy_matrix(np.array([0.1, 0.2, 0.3])))
    np.testing.assert_array_equal(sh.T_parent_joint[:3, 3], [0.0, 0.0, 0.1])
    wr = u.joints["wrist"]
    assert (wr.lower, wr.upper, wr.velocity, wr.effort) == (-np.inf, np.inf, np.inf, 5.0)
    assert any("velocity=0" in n and "wrist" in n for n in u.notes)
    grip = u.joints["grip"]
    assert (grip.mimic.joint, grip.mimic.multiplier, grip.mimic.offset) == ("wrist", 0.5, 0.01)
    np.testing.assert_array_equal(grip.axis, [1.0, 0.0, 0.0])  # URDF's default axis
    fl = u.joints["flange"]
    assert fl.velocity == np.inf and fl.lower == -np.inf  # a fixed joint's limits are ignored
    arm = u.links["arm"]
    assert arm.inertial.mass == 2.5
    np.testing.assert_array_equal(arm.inertial.T_link_com[:3, 3], [0.0, 0.0, 0.25])
    np.testing.assert_array_equal(
        arm.inertial.inertia, [[0.02, 0.001, 0.0], [0.001, 0.025, 0.0], [0.0, 0.0, 0.01]]
    )
    (cyl,) = arm.collisions
    assert (cyl.kind, cyl.size) == ("cylinder", (0.04, 0.5))
    (box,) = u.links["base"].visuals
    assert (box.kind, box.size, box.rgba) == ("box", (0.2, 0.3, 0.1), (0.0, 0.0, 1.0, 1.0))
    (ball,) = u.links["hand"].visuals
    assert (ball.kind, ball.size, ball.rgba) == ("sphere", (0.05,), (1.0, 0.0, 0.0, 0.5))
    assert u.links["tool"].inertial is None


def test_rpy_is_rz_ry_rx() -> None:
    """URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll), a rotation matrix."""
    r, p, y = 0.3, -0.7, 2.1

    def rot(axis: int, a: float) -> np.ndarray:
        c, s = np.cos(a), np.sin(a)
        i, j = [k for k in range(3) if k != axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R if axis != 1 else R.T  # Ry's sine signs are the other way round

    R = rpy_matrix(np.array([r, p, y]))
    np.testing.assert_allclose(R, rot(2, y) @ rot(1, p) @ rot(0, r), atol=1e-15)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_inertia_off_by_rounding_is_repaired_and_reported(tmp_path: Path) -> None:
    bad = 0.5 * INERTIA_ROUNDING_KGM2
    text = URDF.replace('ixx="0.02" ixy="0.001" ixz="0" iyy="0.025" iyz="0" izz="0.01"',
                        f'ixx="{-bad}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"')  # fmt: skip
    u = parse(text, tmp_path)
    assert np.linalg.eigvalsh(u.links["arm"].inertial.inertia).min() >= -1e-12
    assert any("inertia repaired" in n for n in u.notes)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('type="continuous"', 'type="floating"', "use " + ", ".join(JOINT_TYPES)),
        ('<sphere radius="0.05"/>', '<capsule radius="0.05" length="0.1"/>', "not a URDF shape"),
        ('<child link="tool"/>', '<child link="nowhere"/>', "available links: base, arm"),
        ('<axis xyz="1 0 0"/>', '<axis xyz="0 0 0"/>', "zero axis"),
        ('<mass value="2.5"/>', '<mass value="1e6"/>', "non-physical inertial"),
        ('izz="0.01"', 'izz="0.2"', "triangle inequality"),
        ('lower="-1.5" upper="2.0"', 'lower="2.0" upper="-1.5"', "bad <limit>"),
        ('<box size="0.2 0.3 0.1"/>', '<box size="0.2 nan 0.1"/>', "expected 3 finite numbers"),
        ('<sphere radius="0.05"/>', '<sphere radius="-0.05"/>', "sizes must be positive"),
        ('<mimic joint="wrist"', '<mimic joint="elbow"', "mimics unknown joint 'elbow'"),
        ('<joint name="flange" type="fixed">\n    <parent link="hand"/>',
         '<joint name="flange" type="fixed">\n    <parent link="arm"/>', None),
        ('<robot name="toy">', '<robt name="toy">', "not valid XML"),
    ],
    ids=["joint-type", "capsule", "unknown-link", "zero-axis", "mass", "inertia", "limits",
         "nan", "size", "mimic", "reparent-ok", "xml"],
)  # fmt: skip
def test_malformed_urdfs_are_input_errors_naming_the_file(
    tmp_path: Path, old: str, new: str, message: str | None
) -> None:
    """Each defect is an InputError that names the file and says what is allowed; a change
    that keeps the tree valid (reparenting a leaf) parses."""
    assert old in URDF
    text = URDF.replace(old, new)
    if message is None:
        assert parse(text, tmp_path).joints["flange"].parent == "arm"
        return
    with pytest.raises(InputError, match=message) as e:
        parse(text, tmp_path)
    assert str(tmp_path / "toy.urdf") in str(e.value) or e.value.path == tmp_path / "toy.urdf"


def test_a_second_parent_or_a_loose_link_is_refused(tmp_path: Path) -> None:
    two = URDF.replace("</robot>", '<joint name="extra" type="fixed"><parent link="base"/>'
                       '<child link="tool"/></joint></robot>')  # fmt: skip
    with pytest.raises(InputError, match="two parent joints"):
        parse(two, tmp_path)
    loose = URDF.replace('<link name="tool"/>', '<link name="tool"/><link name="stray"/>')
    with pytest.raises(InputError, match="exactly one root link"):
        parse(loose, tmp_path)
