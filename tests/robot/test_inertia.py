"""Missing and tiny inertias of moving bodies are completed and reported
(kinteach.robot.inertia); rounding-level tensor errors are repaired, real ones refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.robot import load_robot
from kinteach.robot.inertia import COMPLETION_MASS_KG

ARM = """<robot name="a">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <link name="l1"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="1 0 0"/>
    <origin xyz="0.4 0 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <link name="l2">{l2}</link>
</robot>"""


def _load(tmp_path: Path, l2: str):
    (tmp_path / "a.urdf").write_text(ARM.format(l2=l2))
    return load_robot(str(tmp_path / "a.urdf"), frames={"ee": "l2"})


def _mass_matrix_rank(robot) -> int:
    import pinocchio as pin

    model, data = robot.pinocchio()
    M = pin.crba(model, data, robot.home)
    return int(np.linalg.matrix_rank(M, tol=1e-12))


def test_massless_moving_link_is_completed(tmp_path: Path) -> None:
    """A moving link without <inertial> gets a small sphere (noted), so M has full rank; the
    same completion is in the text MuJoCo and the log get."""
    r = _load(tmp_path, "")
    assert any("'l2'" in n and "completed" in n for n in r.notes)
    assert r.urdf.links["l2"].inertial.mass == pytest.approx(COMPLETION_MASS_KG)
    assert "<inertial>" in r.urdf_text.split('name="l2"')[1]
    assert _mass_matrix_rank(r) == 2
    mj = r.mujoco()
    assert mj.model.body_mass[mj.link_body["l2"]] == pytest.approx(COMPLETION_MASS_KG)


def test_zero_inertia_about_the_axis_is_completed(tmp_path: Path) -> None:
    """A link with mass on its joint's axis but a zero tensor (no inertia about the axis) has
    its diagonal raised, noted; M has full rank."""
    r = _load(
        tmp_path,
        '<inertial><mass value="0.5"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" '
        'iyz="0"/></inertial>',
    )
    assert any("axis" in n for n in r.notes)
    assert _mass_matrix_rank(r) == 2


def test_good_inertias_are_left_alone(tmp_path: Path) -> None:
    """A link with a plausible inertial is not touched and adds no note."""
    good = (
        '<inertial><origin xyz="0 0.1 0"/><mass value="0.5"/><inertia ixx="0.002" iyy="0.001" '
        'izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    r = _load(tmp_path, good)
    assert not any("complet" in n for n in r.notes)
    assert r.urdf.links["l2"].inertial.mass == 0.5


def test_rounding_errors_repaired_real_errors_refused(tmp_path: Path) -> None:
    """A tensor off by rounding (-3.5e-8 kg m^2, as TIAGo's antennas) is repaired and noted;
    one that misses the triangle inequality by 0.1 kg m^2 is refused naming the link."""
    r = _load(
        tmp_path,
        '<inertial><origin xyz="0 0.1 0"/><mass value="0.5"/><inertia ixx="-3.5e-8" '
        'iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>',
    )
    assert any("repaired" in n for n in r.notes)
    with pytest.raises(InputError, match="link 'l2': implausible inertial"):
        _load(
            tmp_path,
            '<inertial><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.1" ixy="0" '
            'ixz="0" iyz="0"/></inertial>',
        )
