"""Regression: NPZ demos with an empty ``columns``, a data column named ``t`` or
``interaction``, or a mask of strings were accepted (a CSV with the same content is refused)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinteach.demo.readers import read_demo
from kinteach.errors import InputError

T = np.arange(5) * 0.1
X = np.zeros((5, 2))
CASES = {
    "no data columns": {"t": T, "data": X[:, :0], "columns": np.array([], dtype=str)},
    "column named t": {"t": T, "data": X, "columns": np.array(["t", "y"])},
    "column named interaction": {"t": T, "data": X, "columns": np.array(["x", "interaction"])},
    "mask of strings": {
        "t": T,
        "data": X,
        "columns": np.array(["x", "y"]),
        "mask": np.array(["no", "yes", "no", "no", "no"]),
    },
    "mask of 2s": {"t": T, "data": X, "columns": np.array(["x", "y"]), "mask": np.full(5, 2)},
}


@pytest.mark.parametrize("kind", sorted(CASES))
def test_bad_npz_is_input_error(tmp_path: Path, kind: str) -> None:
    """One InputError line naming the NPZ file."""
    p = tmp_path / "d.npz"
    np.savez(p, **CASES[kind])
    with pytest.raises(InputError) as e:
        read_demo(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_npz_bool_mask_still_read(tmp_path: Path) -> None:
    """A boolean (or 0/1) mask is read as the interaction mask."""
    p = tmp_path / "d.npz"
    np.savez(p, t=T, data=X, columns=np.array(["x", "y"]), mask=np.array([0, 1, 1, 0, 0]))
    assert read_demo(p).mask.tolist() == [False, True, True, False, False]


def test_time_message_has_plain_numbers(tmp_path: Path) -> None:
    """The non-increasing-t message shows plain numbers, not numpy reprs."""
    p = tmp_path / "d.csv"
    p.write_text("t,x\n0,1\n0.2,2\n0.1,3\n")
    with pytest.raises(InputError, match=r"t=0\.1 after t=0\.2"):
        read_demo(p)
