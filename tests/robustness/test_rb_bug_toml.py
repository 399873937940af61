"""Regression: teach scripts and scenes with integers beyond the float range (OverflowError),
integers of more than 4300 digits (ValueError) or arrays nested thousands deep (RecursionError)
gave tracebacks instead of an InputError naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from kinteach.errors import InputError
from kinteach.sim.scene import load_scene
from kinteach.teach import load_teach_script

HUGE = "9" * 400  # an integer TOML reads exactly and float() cannot hold
FORCE = '[[force]]\nframe = "ee"\ndirection = {d}\nmagnitude = {m}\n'
CASES = {
    "huge magnitude": (load_teach_script, FORCE.format(d="[0, 0, 1]", m=HUGE), "magnitude"),
    "huge direction entry": (
        load_teach_script,
        FORCE.format(d=f"[0, 0, {HUGE}]", m="1"),
        "direction[2]",
    ),
    "5000-digit integer": (load_teach_script, "name = 1" + "0" * 5000 + "\n", "malformed"),
    "nested 3000 deep": (load_scene, "a = " + "[" * 3000 + "]" * 3000 + "\n", "malformed"),
    "huge obstacle size": (
        load_scene,
        f'[[obstacle]]\nname = "b"\nshape = "sphere"\npos = [0, 0, 0]\nsize = [{HUGE}]\n',
        "size[0]",
    ),
}


@pytest.mark.parametrize("kind", sorted(CASES))
def test_bad_toml_is_input_error(tmp_path: Path, kind: str) -> None:
    """One InputError line naming the file and the key (or 'malformed')."""
    reader, text, key = CASES[kind]
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError) as e:
        reader(p)
    msg = str(e.value)
    assert str(p) in msg and key in msg and "\n" not in msg
