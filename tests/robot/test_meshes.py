"""Meshes of every format a URDF uses, read with their scale into kinteach's MuJoCo model
(kinteach.robot.meshes): binary and ASCII STL, an upper-case suffix, OBJ, DAE."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.robot import load_robot
from kinteach.robot.meshes import MAX_HULL_VERTICES, collision_hull, load_mesh

BOX = (0.1, 0.2, 0.3)  # m, the test mesh's extents
SCALE = (2.0, 1.0, 0.5)
URDF = """<robot name="m">
  <link name="base"/>
  <joint name="j" type="continuous"><parent link="base"/><child link="l"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0"
      iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/{name}" scale="{scale}"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/{name}" scale="{scale}"/></geometry></collision>
  </link>
</robot>"""


def _write_box(path: Path, kind: str) -> None:
    """A BOX-sized box written by trimesh as ``kind`` (stl, stl_ascii, obj, dae)."""
    import trimesh

    data = trimesh.creation.box(extents=BOX).export(file_type=kind)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    if kind == "stl_ascii":
        assert path.read_bytes().startswith(b"solid")


CASES = {
    "binary STL": ("a.stl", "stl"),
    "ASCII STL": ("a.stl", "stl_ascii"),
    "upper-case .STL": ("A.STL", "stl"),
    "OBJ": ("a.obj", "obj"),
    "COLLADA DAE": ("a.dae", "dae"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_mesh_format_with_scale(tmp_path: Path, case: str) -> None:
    """Each format loads with its URDF scale (the box's extents times the scale), and the robot
    compiles in MuJoCo with the visual and the collision hull of that size."""
    import mujoco

    name, kind = CASES[case]
    _write_box(tmp_path / "meshes" / name, kind)
    mesh = load_mesh(tmp_path / "meshes" / name, SCALE)
    ext = mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0)
    assert np.allclose(ext, np.multiply(BOX, SCALE), atol=1e-6)
    (tmp_path / "m.urdf").write_text(URDF.format(name=name, scale=" ".join(map(str, SCALE))))
    r = load_robot(str(tmp_path / "m.urdf"), frames={"ee": "l"})
    mj = r.mujoco()
    assert mj.model.nmesh == 2
    d = mujoco.MjData(mj.model)
    mujoco.mj_forward(mj.model, d)
    for g in range(mj.model.ngeom):  # each geom's axis-aligned box in the world
        if mj.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            half = mj.model.geom_aabb[g][3:]
            assert np.allclose(np.sort(2 * half), np.sort(np.multiply(BOX, SCALE)), atol=1e-6)


def test_large_mesh_collision_hull_is_simplified() -> None:
    """A 10k-vertex sphere's collision hull keeps at most MAX_HULL_VERTICES vertices, all on
    the sphere, and still spans it (extent within 10 %)."""
    import trimesh

    from kinteach.robot.meshes import MeshData

    s = trimesh.creation.icosphere(subdivisions=5, radius=0.1)
    assert len(s.vertices) > 10000
    hull = collision_hull(MeshData(np.asarray(s.vertices), np.asarray(s.faces)))
    assert 4 <= len(hull.vertices) <= MAX_HULL_VERTICES
    assert np.allclose(np.linalg.norm(hull.vertices, axis=1), 0.1, atol=1e-9)
    ext = hull.vertices.max(axis=0) - hull.vertices.min(axis=0)
    assert np.all(ext >= 0.9 * 0.2)


def test_unreadable_and_unknown_meshes(tmp_path: Path) -> None:
    """A mesh of another format (.ply) is refused naming the allowed suffixes; a corrupt STL is
    an InputError naming the file."""
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.ply").write_bytes(b"ply\n")
    (tmp_path / "m.urdf").write_text(URDF.format(name="a.ply", scale="1 1 1"))
    with pytest.raises(InputError, match=r"\.stl, \.obj, \.dae"):
        load_robot(str(tmp_path / "m.urdf"))
    (tmp_path / "meshes" / "bad.stl").write_bytes(b"\x00garbage")
    with pytest.raises(InputError, match="bad.stl"):
        load_mesh(tmp_path / "meshes" / "bad.stl")
