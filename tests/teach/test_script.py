"""Teach-script parsing: the shipped examples load; bad input names the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from kinteach.errors import InputError
from kinteach.resources import data_dir
from kinteach.teach import load_teach_script

GOOD = """
name = "demo"
[[force]]
frame = "r_elbow"
start = 0.5
stop = 4.0
direction = [0.0, -3.0, 4.0]
magnitude = 55
filter = { order = 2, cutoff_hz = 1.0 }

[[guide]]
frame = "ee"
start = 3.0
stop = 8.0
target = [-0.5, 0.006, 0.027]
stiffness = 300.0
damping = 30.0
max_force = 40.0
ramp = 0.3
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "teach.toml"
    p.write_text(text)
    return p


def test_good_script_parses_and_normalises(tmp_path: Path) -> None:
    """Values come through; the direction is normalised; defaults fill the rest."""
    s = load_teach_script(write(tmp_path, GOOD), frames={"r_elbow", "ee"})
    assert s.name == "demo"
    (f,) = s.forces
    assert f.direction == pytest.approx((0.0, -0.6, 0.8))
    assert f.point == (0.0, 0.0, 0.0) and f.magnitude == 55.0 and f.profile.kind == "step"
    assert f.filter is not None and (f.filter.order, f.filter.cutoff_hz) == (2, 1.0)
    (g,) = s.guides
    assert g.target == (-0.5, 0.006, 0.027) and g.offset is None and g.escalate == 0.0
    assert s.frames == ("r_elbow", "ee")


def test_shipped_examples_load() -> None:
    """Every teach/*.toml shipped with kinteach is valid."""
    paths = [
        p for p in sorted(data_dir("teach").glob("*.toml")) if not p.name.endswith(".scene.toml")
    ]
    names = {p.name for p in paths}
    assert {"elbow_55N_step.toml", "new_goal.toml", "elbow_push.toml", "ee_push_20N.toml"} <= names
    for p in paths:
        load_teach_script(p)


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        ("magnitude = 55", "magnitude = -3", "force[0].magnitude", "[0, 500] N, got -3"),
        ("magnitude = 55", "magnitude = 501", "force[0].magnitude", "got 501"),
        ("magnitude = 55", "magnitude = nan", "force[0].magnitude", "got nan"),
        ("magnitude = 55", 'magnitude = "55"', "force[0].magnitude", "must be a number"),
        ("magnitude = 55", "magnitude = true", "force[0].magnitude", "must be a number"),
        ("stiffness = 300.0", "stiffness = -1.0", "guide[0].stiffness", "N/m"),
        ("stiffness = 300.0", "stiffness = 2e5", "guide[0].stiffness", "[0, 100000]"),
        ("damping = 30.0", "damping = inf", "guide[0].damping", "got inf"),
        ("stop = 4.0", "stop = 0.5", "force[0].stop", "must be after start"),
        ("direction = [0.0, -3.0, 4.0]", "direction = [0, 0, 0]", "force[0].direction", "non-zero"),
        ("direction = [0.0, -3.0, 4.0]", "direction = [0, 1]", "force[0].direction", "list of 3"),
        ("order = 2", "order = 3", "force[0].filter.order", "one of 1, 2"),
        ("cutoff_hz = 1.0", "cutoff_hz = 0.0", "force[0].filter.cutoff_hz", "(0, 1000]"),
        ("cutoff_hz = 1.0", "cutoff_hz = 1.0, kind = 1", "force[0].filter.kind", "unknown key"),
        ("max_force = 40.0", "max_forse = 40.0", "guide[0].max_force", "required"),
        ('frame = "ee"', 'frame = "ee"\nstiffnes = 3', "guide[0].stiffnes", "unknown key"),
        (
            "target = [-0.5, 0.006, 0.027]",
            "offset = [0, 0.1, 0]\ntarget = [0, 0, 0]",
            "guide[0].target",
            "exactly one",
        ),
        ("ramp = 0.3", "ramp = 3.0", "guide[0].ramp", "at most"),
        ('name = "demo"', 'name = "demo"\ncolour = 1', "colour", "unknown key"),
        (
            "magnitude = 55",
            'magnitude = 55\nprofile = "sine"',
            "force[0].profile",
            "allowed: pulse, ramp, step",
        ),
        ("magnitude = 55", "magnitude = 55\nramp = 1.0", "force[0].ramp", "only applies"),
        ("stop = 4.0\n", "", None, None),  # valid: a step without stop
    ],
)
def test_bad_values_name_file_and_key(
    tmp_path: Path, old: str, new: str, key: str | None, words: str | None
) -> None:
    """Each bad value raises InputError starting with the file, then the key, then the reason."""
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    if key is None:
        load_teach_script(p)
        return
    with pytest.raises(InputError) as e:
        load_teach_script(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: {key}: "), msg
    assert words in msg
    assert "\n" not in msg


def test_unknown_frame_lists_allowed(tmp_path: Path) -> None:
    """A frame the robot lacks is an error listing the allowed frames."""
    with pytest.raises(
        InputError,
        match=r"force\[0\]\.frame: unknown frame 'r_elbow'; "
        r"allowed: ee, elbow",
    ):
        load_teach_script(write(tmp_path, GOOD), frames=["ee", "elbow"])


def test_malformed_and_missing_files(tmp_path: Path) -> None:
    """Malformed TOML and a missing file are InputErrors naming the file."""
    with pytest.raises(InputError, match="malformed TOML"):
        load_teach_script(write(tmp_path, "name = "))
    with pytest.raises(InputError, match="cannot read"):
        load_teach_script(tmp_path / "nope.toml")
    with pytest.raises(InputError, match=r"force: must be an array of tables"):
        load_teach_script(write(tmp_path, "force = 3"))


def test_pulse_needs_stop(tmp_path: Path) -> None:
    """profile = "pulse" without stop names force[0].stop."""
    text = GOOD.replace("stop = 4.0\n", "", 1)
    text = text.replace("magnitude = 55", 'magnitude = 5\nprofile = "pulse"')
    with pytest.raises(InputError, match=r"force\[0\]\.stop: is required"):
        load_teach_script(write(tmp_path, text))
