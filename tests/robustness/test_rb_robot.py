"""robot.toml and URDF: malformed and non-physical input (bugs fixed in kinteach/robot) and the
mesh-path safety rule (meshes only under the robot's folder)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from kinteach.errors import InputError


def _robot_dir(seeds, tmp_path: Path, toml: bytes | None = None, urdf: str | None = None) -> Path:
    d = tmp_path / "robot"
    shutil.copytree(seeds["robot_dir"], d)
    if toml is not None:
        (d / "robot.toml").write_bytes(toml)
    if urdf is not None:
        (d / "robot.urdf").write_text(urdf)
    return d


def _load(d: Path):
    from kinteach.robot import load_robot

    return load_robot(str(d / "robot.urdf"))


def _refused(d: Path, name: str) -> None:
    with pytest.raises(InputError) as e:
        _load(d)
    assert name in str(e.value) and "\n" not in str(e.value)


def test_robot_toml_not_utf8(seeds, tmp_path: Path) -> None:
    """A latin-1 byte in robot.toml is an InputError naming robot.toml."""
    toml = seeds["robot_dir"].joinpath("robot.toml").read_bytes() + "\n# µ".encode("latin-1")
    _refused(_robot_dir(seeds, tmp_path, toml=toml), "robot.toml")


@pytest.mark.parametrize("where", ["home_deg", "dynamics"])
def test_robot_toml_huge_integer(seeds, tmp_path: Path, where: str) -> None:
    """A 400-digit integer for a home angle or the damping is an InputError."""
    toml = seeds["robot_dir"].joinpath("robot.toml").read_bytes()
    old = b"joint_a1 = -7.0" if where == "home_deg" else b"damping = 0.0"
    toml = toml.replace(old, old.split(b"=")[0] + b"= " + b"9" * 400)
    _refused(_robot_dir(seeds, tmp_path, toml=toml), "robot.toml")


@pytest.mark.parametrize("extra", [b"x = " + b"[" * 3000 + b"]" * 3000, b"name = 1" + b"0" * 5000])
def test_robot_toml_deeply_nested(seeds, tmp_path: Path, extra: bytes) -> None:
    """Pathological TOML is an InputError naming robot.toml."""
    toml = seeds["robot_dir"].joinpath("robot.toml").read_bytes() + b"\n" + extra + b"\n"
    _refused(_robot_dir(seeds, tmp_path, toml=toml), "robot.toml")


def test_robot_toml_infinite_damping(seeds, tmp_path: Path) -> None:
    """A non-finite joint damping is refused."""
    toml = seeds["robot_dir"].joinpath("robot.toml").read_bytes()
    toml = toml.replace(b"damping = 0.0", b"damping = inf")
    _refused(_robot_dir(seeds, tmp_path, toml=toml), "robot.toml")


def test_urdf_non_physical_mass(seeds, tmp_path: Path) -> None:
    """A link mass of 1e300 kg is refused."""
    u = seeds["robot_dir"].joinpath("robot.urdf").read_text()
    u = re.sub(r'<mass value="[^"]*"', '<mass value="1e300"', u, count=1)
    _refused(_robot_dir(seeds, tmp_path, urdf=u), "robot.urdf")


def test_urdf_pinocchio_refuses(seeds, tmp_path: Path) -> None:
    """A URDF whose only link has no joints loads, or fails with an InputError (no Pinocchio
    exception escapes)."""
    d = _robot_dir(seeds, tmp_path, urdf='<robot name="a"><link name="a"/></robot>')
    (d / "robot.toml").unlink()
    try:
        _load(d)
    except InputError as e:  # accepting it is fine too
        assert "\n" not in str(e)  # noqa: PT017


MESHES = {
    "parent folder (../), missing": ("../../../etc/passwd.stl", "not found"),
    "absolute path, missing": ("/etc/hostname.stl", "not found"),
    "package:// with ../ out of the package": ("package://pkg/../../../outside.stl", "pkg"),
    "package:// of an unknown package": ("package://nopkg/a.stl", "package 'nopkg' not found"),
    "file:// absolute, missing": ("file:///etc/a.stl", "not found"),
    "unknown URL scheme": ("http://example.com/a.stl", "only package://"),
}


@pytest.mark.parametrize("kind", sorted(MESHES))
def test_bad_mesh_paths_are_refused(seeds, tmp_path: Path, kind: str) -> None:
    """A mesh filename that names no file (resolved as ROS does: relative to the URDF, absolute,
    file://, package:// within its package) is refused in one line naming the URDF and why."""
    import rb_helpers as rb

    name, needle = MESHES[kind]
    u = seeds["robot_dir"].joinpath("robot.urdf").read_text()
    u = re.sub(
        r'<cylinder radius="[^"]*" length="[^"]*"/>', f'<mesh filename="{name}"/>', u, count=1
    )
    d = _robot_dir(seeds, tmp_path, urdf=u)
    with pytest.raises(InputError, match=re.escape(needle)) as e:
        _load(d)
    assert "robot.urdf" in str(e.value) and "\n" not in str(e.value)
    rb.record("library", "URDF mesh path", kind, rb.REJECTED)
