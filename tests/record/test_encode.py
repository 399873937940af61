"""TopicEncoder: each topic's bytes equal ``dumps`` of the documented payload."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from kinteach.record.encode import TopicEncoder
from kinteach.record.jsontext import dumps


def test_frames_match_dumps_with_and_without_references() -> None:
    """/frames from the cached template equals ``dumps`` (error_m = |pos - ref_pos| added), on
    the first call and on a second call of the same structure with other values."""
    enc = TopicEncoder()
    for p in ([0.1, 0.2, 0.3], [-1.5, 2e-9, 7.0]):
        poses = {
            "b": (p, [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.5, 0.5, 0.5]),
            "a": (np.array(p), (0.0, 1.0, 0.0, 0.0), None, None),
        }
        want = {"frames": {
            "a": {"error_m": None, "pos": p, "quat": [0.0, 1.0, 0.0, 0.0], "ref_pos": None,
                  "ref_quat": None},
            "b": {"error_m": math.dist(p, (0, 0, 0)), "pos": p, "quat": [1.0, 0.0, 0.0, 0.0],
                  "ref_pos": [0.0, 0.0, 0.0], "ref_quat": [0.5, 0.5, 0.5, 0.5]},
        }}  # fmt: skip
        assert enc.frames(poses) == dumps(want)


def test_non_finite_values_are_null() -> None:
    """A NaN or inf leaves the template path: it is written as null, the rest unchanged."""
    enc = TopicEncoder()
    got = json.loads(enc.joint_state(("j1", "j2"), [float("nan"), 1.0], [0.0, 0.0], [np.inf, 2]))
    assert got == {"names": ["j1", "j2"], "q": [None, 1.0], "qd": [0.0, 0.0], "tau": [None, 2.0]}
    tube = json.loads(enc.tube("ee", float("inf"), 0.1, None, 0.2))
    assert tube == {"deviation_r": None, "deviation_t": None, "frame": "ee", "radius_r": 0.2,
                    "radius_t": 0.1}  # fmt: skip


def test_names_must_be_strings() -> None:
    """A name that is not a string is refused with the value in the message."""
    with pytest.raises(TypeError, match="names are strings, got 3"):
        TopicEncoder().interaction(3, True, 1.0)  # type: ignore[arg-type]
