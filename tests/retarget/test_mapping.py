"""Marker mappings: the shipped justin19 mapping and the errors of bad files."""

from __future__ import annotations

from pathlib import Path

import pytest

from kinteach.errors import InputError
from kinteach.retarget import MARKER_SET, load_mapping


def test_default_mapping_covers_the_marker_set(justin, mapping) -> None:
    """justin19's shipped mapping springs every marker of the documented set to a robot link,
    with positive gains."""
    assert set(mapping.markers) == set(MARKER_SET)
    for s in mapping.springs:
        assert s.link in justin.urdf.links
        assert s.stiffness > 0 and s.damping > 0


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (
            '[marker.a]\nframe = "r_hand"\nstiffness = 1.0\ndamping = 1.0\nstifness = 2',
            "unknown key",
        ),
        ('[marker.a]\nframe = "nope"\nstiffness = 1.0\ndamping = 1.0', "unknown frame 'nope'"),
        ('[marker.a]\nframe = "r_hand"\nstiffness = -1.0\ndamping = 1.0', "outside"),
        ('[marker.a]\nframe = "r_hand"\ndamping = 1.0', "missing key 'stiffness'"),
        ('robot = "lwr4"\n[marker.a]\nframe = "r_hand"\nstiffness = 1\ndamping = 1', "robot"),
        ("joint_damping = 1.0", "at least one"),
        ("[marker", "cannot read"),
    ],
)
def test_bad_mappings(tmp_path: Path, justin, text: str, needle: str) -> None:
    """Unknown keys and frames, negative or missing gains, the wrong robot and bad TOML are
    InputErrors naming the file."""
    p = tmp_path / "map.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=needle) as info:
        load_mapping(p, justin)
    assert str(p) in str(info.value)
