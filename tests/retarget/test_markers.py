"""Marker CSV files: round trip and the errors for bad captures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.retarget import MARKER_SET, MarkerTrajectory, read_markers, write_markers


def _traj(T: int = 20, scale: float = 1.0) -> MarkerTrajectory:
    t = np.arange(T) * 0.01
    base = np.array(
        [
            [0, 0, 1.0],
            [0.1, 0, 1.3],
            [0, 0, 1.7],
            [0.1, -0.3, 1.2],
            [0.4, -0.2, 1.5],
            [0.1, 0.3, 1.2],
            [0.3, 0.2, 1.1],
        ]
    )
    P = base[None] + 0.01 * np.sin(t)[:, None, None]
    return MarkerTrajectory(t, MARKER_SET, scale * P)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "m.csv"
    p.write_text(text)
    return p


def _csv(traj: MarkerTrajectory) -> str:
    rows = [",".join(["t", *(f"{n}_{a}" for n in traj.names for a in "xyz")])]
    for k in range(traj.t.size):
        rows.append(
            ",".join([repr(float(traj.t[k])), *(repr(float(v)) for v in traj.positions[k].ravel())])
        )
    return "\n".join(rows) + "\n"


def test_write_read_round_trip(tmp_path: Path) -> None:
    """write_markers then read_markers gives the same times and positions (to 1e-5 m)."""
    traj = _traj()
    write_markers(tmp_path / "m.csv", traj, comment="hello")
    back = read_markers(tmp_path / "m.csv")
    assert back.names == MARKER_SET
    np.testing.assert_allclose(back.t, traj.t, atol=1e-4)
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-5)


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda s: s.replace("l_hand_x", "l_hnd_x"), "missing markers l_hand"),
        (lambda s: s.replace("\n0.05,", "\n0.05,,", 1), "line 7: 23 cells for 22 columns"),
        (lambda s: s.replace("\n0.05,", "\n0.04,", 1), "strictly increasing"),
        (lambda s: s.replace("\n0.19,", "\n0.5,", 1), "time gap"),
    ],
)
def test_bad_files_name_the_problem(tmp_path: Path, edit, needle: str) -> None:
    """Missing markers, a ragged row, non-increasing t and time gaps are InputErrors naming the
    file."""
    text = edit(_csv(_traj()))
    p = _write(tmp_path, text)
    with pytest.raises(InputError, match=needle) as info:
        read_markers(p, required=MARKER_SET)
    assert str(p) in str(info.value)


@pytest.mark.parametrize("cell", ["", "nan", "abc", "inf"])
def test_gaps_in_cells_are_errors(tmp_path: Path, cell: str) -> None:
    """Empty, NaN, inf or non-numeric cells are a gap: InputError with line and column."""
    lines = _csv(_traj()).splitlines()
    cells = lines[5].split(",")
    cells[4] = cell
    lines[5] = ",".join(cells)
    p = _write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"line 6, column chest_x"):
        read_markers(p)


def test_millimetres_are_detected(tmp_path: Path) -> None:
    """A capture in millimetres (coordinates ~1000) says to convert to metres."""
    p = _write(tmp_path, _csv(_traj(scale=1000.0)))
    with pytest.raises(InputError, match="looks like millimetres; convert to metres"):
        read_markers(p)


def test_markers_far_apart_are_detected(tmp_path: Path) -> None:
    """Coordinates under 10 m but markers 4 m apart (e.g. decimetres, or one marker's axis in
    mm) are flagged as a unit mistake too."""
    traj = _traj()
    P = traj.positions.copy()
    P[:, 4, 0] += 4.0
    p = _write(tmp_path, _csv(MarkerTrajectory(traj.t, traj.names, P)))
    with pytest.raises(InputError, match="apart: looks like millimetres"):
        read_markers(p)
