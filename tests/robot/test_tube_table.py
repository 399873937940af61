"""robot.toml ``[tube]`` (kinteach.robot.tube): the tube controller's frames and Table II gains
per robot, parsed and checked by the loader, read by the controller's frame resolution."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from kinteach.control.tube_options import resolve_frames
from kinteach.errors import InputError
from kinteach.resources import data_dir
from kinteach.robot import load_robot
from kinteach.robot.tube import FALLBACK

LWR_FRAMES = '[frames]\nee = "flange"\nelbow = "link_4"\nwrist = "link_6"\n'


def _lwr_with(tmp_path: Path, toml: str) -> Path:
    """The shipped LWR's URDF beside a robot.toml of ``toml`` (its frames, no home)."""
    shutil.copy(data_dir("robots") / "lwr4" / "robot.urdf", tmp_path / "robot.urdf")
    (tmp_path / "robot.toml").write_text(toml + "\n" + LWR_FRAMES)
    return tmp_path / "robot.urdf"


def test_shipped_tables_hold_table_ii() -> None:
    """justin19: [Lee2011] Table II's frames (head under joint PD) and gains (torso and chest
    orientation 800/1600/3, hand 100/100/3, positions 1500/1500/30); lwr4: flange and elbow."""
    j = load_robot("justin19").tube
    assert j.frames == {"torso": "orientation", "r_elbow": "position", "r_hand": "pose",
                        "l_elbow": "position", "l_hand": "pose"}  # fmt: skip
    assert j.position_frames == ("head",)
    assert j.gains_for("torso", "r") == j.gains_for("chest", "r") == (800.0, 1600.0, 3.0)
    assert j.gains_for("r_hand", "r") == (100.0, 100.0, 3.0)
    assert j.gains_for("r_elbow", "t") == j.gains_for("torso", "t") == (1500.0, 1500.0, 30.0)
    lwr = load_robot("lwr4").tube
    assert lwr.frames == {"ee": "pose", "elbow": "position"} and lwr.position_frames == ()
    assert lwr.gains_for("ee", "r") == (100.0, 100.0, 3.0)


def test_the_controller_reads_the_robots_table(tmp_path: Path) -> None:
    """The tube frames and gains of a run come from the robot's table: a robot.toml with other
    frames and gains gives them (the same call on the shipped LWR does not)."""
    toml = ('[tube]\nframes = { wrist = "position" }\nposition_frames = ["elbow"]\n'
            "position_gains = [900.0, 1200.0, 20.0]\n"
            "[tube.gains]\nee = { orientation = [50.0, 60.0, 2.0] }\n")  # fmt: skip
    robot = load_robot(str(_lwr_with(tmp_path, toml)))
    prim = {"ee": (True, True), "elbow": (True, False)}
    specs, pos = resolve_frames(robot.tube, prim, {})
    got = {s.name: (s.translation, s.rotation) for s in specs}
    assert pos == ("elbow",)
    assert got == {"wrist": ((900.0, 1200.0, 20.0), None),
                   "ee": ((900.0, 1200.0, 20.0), (50.0, 60.0, 2.0))}  # fmt: skip
    shipped, _ = resolve_frames(load_robot("lwr4").tube, prim, {})
    assert {s.name: (s.translation, s.rotation) for s in shipped} == {
        "ee": ((1500.0, 1500.0, 30.0), (100.0, 100.0, 3.0)),
        "elbow": ((1500.0, 1500.0, 30.0), None),
    }


def test_a_robot_without_the_table_falls_back(tmp_path: Path) -> None:
    """No [tube] (a robot from the wild): no default tube frames, the primitive's frames with
    positions as the hands and orientations as the hand's unless named torso or chest."""
    robot = load_robot(str(_lwr_with(tmp_path, "")))
    assert robot.tube == FALLBACK
    prim = {"ee": (True, True), "chest": (False, True), "torso": (True, True)}
    specs, pos = resolve_frames(robot.tube, prim, {})
    assert pos == ()
    assert {s.name: (s.translation, s.rotation) for s in specs} == {
        "ee": ((1500.0, 1500.0, 30.0), (100.0, 100.0, 3.0)),
        "chest": (None, (800.0, 1600.0, 3.0)),
        "torso": ((1500.0, 1500.0, 30.0), (800.0, 1600.0, 3.0)),
    }


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ("[tube]\nradius = 0.1\n", "unknown key tube.radius; allowed: frames"),
        ('[tube]\nframes = { ee = "twist" }\n', "tube.frames.ee = 'twist': use pose"),
        ('[tube]\nframes = { hand = "pose" }\n', "tube.frames: unknown frame 'hand'; frames: ee"),
        ('[tube]\nposition_frames = "elbow"\n', "tube.position_frames = 'elbow'"),
        ('[tube]\nframes = { ee = "pose" }\nposition_frames = ["ee"]\n', "in both"),
        ("[tube]\nposition_gains = [1500.0, 30.0]\n", "tube.position_gains = [1500.0, 30.0]"),
        ("[tube]\norientation_gains = [1.0, -1.0, 3.0]\n", "three finite numbers > 0"),
        ("[tube.gains]\nee = { rotation = [1.0, 1.0, 1.0] }\n", "tube.gains.ee.rotation"),
        ("[tube.gains]\nnope = { position = [1.0, 1.0, 1.0] }\n", "tube.gains: unknown frame"),
        ("tube = 3\n", "[tube] must be a table"),
    ],
)
def test_a_bad_table_names_the_file_and_the_key(tmp_path: Path, toml: str, needle: str) -> None:
    """Each malformed [tube] is an InputError (exit 2 at the CLI) naming robot.toml and the
    key, with what is allowed."""
    with pytest.raises(InputError) as e:
        load_robot(str(_lwr_with(tmp_path, toml)))
    msg = str(e.value)
    assert str(tmp_path / "robot.toml") in msg and needle in msg, msg
