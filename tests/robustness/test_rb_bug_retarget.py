"""Regression: marker CSVs without marker columns (np.stack ValueError) or with a quoted cell
spanning lines (zip ValueError), and mappings with huge integers (OverflowError), gave
tracebacks instead of an InputError naming the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from kinteach.errors import InputError
from kinteach.retarget.markers import read_markers

MARKER_CASES = {
    "no marker columns": "t,b\n0,1\n0.01,2\n",
    "quoted cell over two lines": 't,a_x,a_y,a_z\n0,0,0,"1\n2"\n0.01,0,0,0\n',
}


@pytest.mark.parametrize("kind", sorted(MARKER_CASES))
def test_bad_marker_csv_is_input_error(tmp_path: Path, kind: str) -> None:
    """One InputError line naming the marker file."""
    p = tmp_path / "m.csv"
    p.write_text(MARKER_CASES[kind])
    for required in (None, ["pelvis"]):
        with pytest.raises(InputError) as e:
            read_markers(p, required=required)
        assert str(p) in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("value", ["9" * 400, "1" + "0" * 5000])
def test_mapping_huge_integer_is_input_error(seeds, tmp_path: Path, value: str) -> None:
    """A stiffness beyond the float range (or beyond 4300 digits) is an InputError."""
    from kinteach.retarget.mapping import load_mapping
    from kinteach.robot import load_robot

    p = tmp_path / "map.toml"
    p.write_text(seeds["mapping"].read_text().replace("stiffness = 5000.0", f"stiffness = {value}"))
    with pytest.raises(InputError) as e:
        load_mapping(p, load_robot("justin19"))
    assert str(p) in str(e.value) and "\n" not in str(e.value)
