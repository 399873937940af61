"""Scenes: the shipped example loads; bad entries name the file and the key; orientation
matches MuJoCo's euler convention."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.resources import data_dir
from kinteach.sim.scene import Obstacle, load_scene

QUAT_TOL = 1e-12  # same formula up to rounding

GOOD = """
name = "s"
[[obstacle]]
name = "post"
shape = "cylinder"
pos = [0.0, 0.7, 0.5]
size = [0.05, 0.5]
euler = [10.0, 20.0, 30.0]

[[obstacle]]
name = "crate"
shape = "box"
pos = [0.5, 0, 0.2]
size = [0.1, 0.2, 0.3]
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


def test_good_scene(tmp_path: Path) -> None:
    """Entries come through with MuJoCo sizes; euler defaults to 0; lookup by name."""
    s = load_scene(write(tmp_path, GOOD))
    assert [o.name for o in s.obstacles] == ["post", "crate"]
    assert s["post"].size == (0.05, 0.5) and s["post"].mujoco_size == (0.05, 0.5, 0.0)
    assert s["crate"].euler == (0.0, 0.0, 0.0) and s["crate"].quat_wxyz == (1.0, 0.0, 0.0, 0.0)
    with pytest.raises(KeyError, match="obstacles: post, crate"):
        s["table"]


def test_shipped_scene_loads() -> None:
    """Every teach/*.scene.toml is a valid scene."""
    paths = sorted(data_dir("teach").glob("*.scene.toml"))
    assert paths
    for p in paths:
        assert load_scene(p).obstacles


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        ('name = "crate"', 'name = "post"', "obstacle[1].name", "repeats 'post'"),
        ("size = [0.05, 0.5]", "size = [0.05, -0.5]", "obstacle[0].size[1]", "(0, 100]"),
        ("size = [0.05, 0.5]", "size = [0.05]", "obstacle[0].size", "[radius, half-length]"),
        ("size = [0.1, 0.2, 0.3]", "size = [0.1, 0.2]", "obstacle[1].size", "half-extents"),
        ("pos = [0.5, 0, 0.2]", "pos = [500, 0, 0.2]", "obstacle[1].pos[0]", "[-100, 100] m"),
        ("pos = [0.5, 0, 0.2]", "pos = [nan, 0, 0.2]", "obstacle[1].pos[0]", "got nan"),
        ('shape = "box"', 'shape = "cone"', "obstacle[1].shape", "allowed: box, capsule"),
        ('shape = "box"', 'shape = "box"\ncolor = 1', "obstacle[1].color", "unknown key"),
        ("pos = [0.5, 0, 0.2]\n", "", "obstacle[1].pos", "is required"),
        ('name = "crate"', 'name = ""', "obstacle[1].name", "must not be empty"),
    ],
)
def test_bad_entries(tmp_path: Path, old: str, new: str, key: str, words: str) -> None:
    """Each bad entry is an InputError: file, key, reason, one line."""
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as e:
        load_scene(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: {key}: "), msg
    assert words in msg and "\n" not in msg


@pytest.mark.parametrize("euler", [(10.0, 20.0, 30.0), (90.0, 0.0, 0.0), (-45.0, 120.0, 270.0)])
def test_quaternion_matches_mujoco(euler: tuple[float, float, float]) -> None:
    """quat_wxyz equals mujoco.mju_euler2Quat with MuJoCo's default sequence "xyz"."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.radians(euler), "xyz")
    got = Obstacle("o", "sphere", (0.0, 0.0, 0.0), (0.1,), euler).quat_wxyz
    np.testing.assert_allclose(got, q, atol=QUAT_TOL)


def test_obstacle_rejects_bad_values_directly() -> None:
    """Constructing an Obstacle in code checks shape and size too."""
    with pytest.raises(ValueError, match="radius"):
        Obstacle("o", "sphere", (0.0, 0.0, 0.0), (0.1, 0.2))
    with pytest.raises(ValueError, match="shape"):
        Obstacle("o", "cone", (0.0, 0.0, 0.0), (0.1,))
