"""package://, file:// and relative mesh names resolved as ROS resolves them
(kinteach.robot.packages), one test per case."""

from __future__ import annotations

from pathlib import Path

import pytest

from kinteach.errors import InputError
from kinteach.robot.packages import PackageResolver

NO_ENV: dict[str, str] = {}  # an environment without ROS_PACKAGE_PATH / AMENT_PREFIX_PATH


def _file(p: Path) -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(b"solid x\nendsolid x\n")
    return p


def _urdf(p: Path) -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("<robot name='r'/>")
    return p


def test_ancestor_folder_named_like_the_package(tmp_path: Path) -> None:
    """package://arm/meshes/a.stl resolves in the URDF's ancestor folder called ``arm``."""
    mesh = _file(tmp_path / "arm" / "meshes" / "a.stl")
    urdf = _urdf(tmp_path / "arm" / "urdf" / "r.urdf")
    got = PackageResolver(environ=NO_ENV).resolve("package://arm/meshes/a.stl", urdf)
    assert got == mesh.resolve()


def test_ancestor_declaring_the_package_in_package_xml(tmp_path: Path) -> None:
    """An ancestor whose package.xml says <name>arm</name> is package arm, whatever its
    folder's name (a git checkout called arm_description-main)."""
    root = tmp_path / "arm_description-main"
    (root).mkdir()
    (root / "package.xml").write_text("<package><name>arm</name></package>")
    mesh = _file(root / "m" / "a.obj")
    urdf = _urdf(root / "urdf" / "r.urdf")
    assert PackageResolver(environ=NO_ENV).resolve("package://arm/m/a.obj", urdf) == mesh


def test_sibling_package_in_a_workspace(tmp_path: Path) -> None:
    """A package beside an ancestor (a workspace's src/) is found: src/arm_meshes for a URDF in
    src/arm_bringup/urdf."""
    mesh = _file(tmp_path / "src" / "arm_meshes" / "a.dae")
    urdf = _urdf(tmp_path / "src" / "arm_bringup" / "urdf" / "r.urdf")
    assert PackageResolver(environ=NO_ENV).resolve("package://arm_meshes/a.dae", urdf) == mesh


def test_ros_package_path(tmp_path: Path) -> None:
    """ROS_PACKAGE_PATH entries are searched for a package.xml declaring the name."""
    pkg = tmp_path / "ws" / "src" / "group" / "arm_pkg"
    pkg.mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>arm</name></package>")
    mesh = _file(pkg / "a.stl")
    urdf = _urdf(tmp_path / "elsewhere" / "r.urdf")
    env = {"ROS_PACKAGE_PATH": str(tmp_path / "ws")}
    assert PackageResolver(environ=env).resolve("package://arm/a.stl", urdf) == mesh


def test_ament_prefix_path(tmp_path: Path) -> None:
    """AMENT_PREFIX_PATH prefixes give PREFIX/share/NAME (a ROS 2 install)."""
    mesh = _file(tmp_path / "install" / "share" / "arm" / "meshes" / "a.stl")
    urdf = _urdf(tmp_path / "elsewhere" / "r.urdf")
    env = {"AMENT_PREFIX_PATH": f"/nonexistent:{tmp_path / 'install'}"}
    assert PackageResolver(environ=env).resolve("package://arm/meshes/a.stl", urdf) == mesh


def test_package_dir_wins(tmp_path: Path) -> None:
    """--package-dir NAME=DIR is searched first, before a matching ancestor."""
    _file(tmp_path / "arm" / "a.stl")
    mine = _file(tmp_path / "mine" / "a.stl")
    urdf = _urdf(tmp_path / "arm" / "urdf" / "r.urdf")
    r = PackageResolver({"arm": str(tmp_path / "mine")}, environ=NO_ENV)
    assert r.resolve("package://arm/a.stl", urdf) == mine


def test_unknown_package_names_where_it_looked(tmp_path: Path) -> None:
    """An unknown package is an InputError naming the URDF, the package, the places searched
    and the --package-dir remedy."""
    urdf = _urdf(tmp_path / "r.urdf")
    with pytest.raises(InputError) as e:
        PackageResolver(environ=NO_ENV).resolve("package://nopkg/a.stl", urdf)
    msg = str(e.value)
    assert str(urdf) in msg and "'nopkg'" in msg and "ROS_PACKAGE_PATH" in msg
    assert "--package-dir nopkg=DIR" in msg


def test_package_uri_may_not_leave_the_package(tmp_path: Path) -> None:
    """package://arm/../../x.stl leaves the package folder: refused, naming it."""
    _file(tmp_path / "x.stl")
    urdf = _urdf(tmp_path / "a" / "arm" / "r.urdf")
    with pytest.raises(InputError, match="escapes its package folder"):
        PackageResolver(environ=NO_ENV).resolve("package://arm/../../x.stl", urdf)


def test_file_uri_and_relative_paths(tmp_path: Path) -> None:
    """file:///abs and absolute paths name that file; a relative path (../meshes/a.stl, as
    in urdf/ beside meshes/) is relative to the URDF's folder."""
    mesh = _file(tmp_path / "meshes" / "a.stl")
    urdf = _urdf(tmp_path / "urdf" / "r.urdf")
    r = PackageResolver(environ=NO_ENV)
    assert r.resolve(f"file://{mesh}", urdf) == mesh
    assert r.resolve(str(mesh), urdf) == mesh
    assert r.resolve("../meshes/a.stl", urdf) == mesh
    with pytest.raises(InputError, match="not found"):
        r.resolve("../meshes/b.stl", urdf)
