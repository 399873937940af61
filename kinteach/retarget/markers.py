"""Motion-capture marker files: CSV of ``t`` then ``<marker>_x, <marker>_y, <marker>_z`` (m).

The format (read by ``read_markers``, written by ``write_markers``):

- optional ``#`` comment lines, then a header; column ``t`` (s, strictly increasing) and three
  columns per marker, ``<name>_x``, ``<name>_y``, ``<name>_z``, in metres, in a z-up world with the
  performer facing +x (the robot's forward); other columns are ignored;
- the documented marker set ``MARKER_SET`` ([Lee2011] Sec. VI: pelvis, chest, head, elbows,
  hands): ``pelvis`` (sacrum / mid-hip), ``chest`` (sternum), ``head`` (centre of the head),
  ``r_elbow``, ``l_elbow`` (lateral epicondyle), ``r_hand``, ``l_hand`` (back of the hand /
  palm centre). A mapping file may use any subset or other names; the file must hold every
  marker its mapping names.

Checks, each an ``InputError`` naming the file: a missing marker (which), an empty or
non-numeric cell or NaN/inf (row and column), a time gap above ``MAX_GAP_S``, non-increasing
``t``, fewer than ``MIN_SAMPLES`` rows, and millimetres given as metres (``|coordinate| >
MAX_COORD_M`` or two markers farther apart than ``MAX_SPAN_M`` at some sample).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinteach.errors import InputError
from kinteach.fileio import atomic_write

MARKER_SET = ("pelvis", "chest", "head", "r_elbow", "r_hand", "l_elbow", "l_hand")
AXES = ("x", "y", "z")
MAX_GAP_S = 0.1  # s: a longer time step between samples is a gap in the capture
MAX_COORD_M = 10.0  # m: a larger coordinate means the file is in millimetres
MAX_SPAN_M = 3.0  # m: no two upper-body markers of a human are farther apart
MIN_SAMPLES = 2


@dataclass(frozen=True, slots=True)
class MarkerTrajectory:
    """Marker positions over time.

    Attributes:
        t: (T,) s, strictly increasing.
        names: the M marker names.
        positions: (T, M, 3) m, world frame (z up).
        source: the file it came from.
    """

    t: np.ndarray
    names: tuple[str, ...]
    positions: np.ndarray
    source: str = "<memory>"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        P = np.asarray(self.positions, dtype=float)
        if t.ndim != 1 or P.shape != (t.size, len(self.names), 3):
            raise ValueError(
                f"MarkerTrajectory: t (T,) and positions (T, M={len(self.names)}, 3) expected, "
                f"got {t.shape} and {P.shape}"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "positions", P)
        object.__setattr__(self, "names", tuple(self.names))

    def marker(self, name: str) -> np.ndarray:
        """(T, 3) positions of one marker, m."""
        return self.positions[:, self.names.index(name)]

    def select(self, names: Sequence[str]) -> MarkerTrajectory:
        """The trajectory of ``names`` only, in that order (InputError naming missing ones)."""
        missing = [n for n in names if n not in self.names]
        if missing:
            raise InputError(
                f"missing markers {', '.join(missing)} (columns <name>_x/_y/_z); the file has: "
                f"{', '.join(self.names) or '(none)'}",
                path=self.source,
            )
        idx = [self.names.index(n) for n in names]
        return MarkerTrajectory(self.t, tuple(names), self.positions[:, idx], self.source)


def read_markers(
    path: str | os.PathLike[str], required: Sequence[str] | None = None
) -> MarkerTrajectory:
    """Read and check a marker CSV (see the module docstring); ``required`` selects markers."""
    from kinteach import limits

    p = Path(path)
    limits.check_text_file(p, "marker CSV", max_bytes=limits.MAX_CSV_BYTES,
                           max_line_bytes=limits.MAX_LINE_BYTES,
                           max_lines=limits.MAX_DEMO_SAMPLES + 1000)  # fmt: skip
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such marker file", path=p) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read marker file: {e}", path=p) from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip()]
    lines = [(i, ln) for i, ln in lines if not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("empty marker file (expected a header t,<marker>_x,...)", path=p)
    try:
        rows = list(csv.reader([ln for _, ln in lines], strict=True))
    except csv.Error as e:
        raise InputError(f"malformed CSV: {e}", path=p) from None
    if len(rows) != len(lines):  # a quoted cell spanning lines
        raise InputError("malformed CSV: a quoted cell spans lines", path=p)
    header = [h.strip() for h in rows[0]]
    if "t" not in header:
        raise InputError(f"no column 't'; header: {','.join(header)}", path=p)
    names = _marker_names(header)
    if not names:
        raise InputError(
            f"no marker columns (<name>_x, <name>_y, <name>_z); header: {','.join(header)}",
            path=p,
        )
    data = _numbers(rows[1:], [i for i, _ in lines[1:]], header, p)
    if data.shape[0] < MIN_SAMPLES:
        raise InputError(f"needs at least {MIN_SAMPLES} samples, has {data.shape[0]}", path=p)
    col = {h: k for k, h in enumerate(header)}
    t = data[:, col["t"]]
    P = np.stack([[data[:, col[f"{n}_{a}"]] for a in AXES] for n in names], axis=0)  # (M, 3, T)
    traj = MarkerTrajectory(t, names, np.transpose(P, (2, 0, 1)), str(p))
    if required is not None:
        traj = traj.select(required)
    check_markers(traj)
    return traj


def _marker_names(header: list[str]) -> tuple[str, ...]:
    names = []
    for h in header:
        if h.endswith("_x") and all(f"{h[:-2]}_{a}" in header for a in AXES):
            names.append(h[:-2])
    return tuple(names)


def _numbers(rows: list[list[str]], lineno: list[int], header: list[str], p: Path) -> np.ndarray:
    out = np.empty((len(rows), len(header)))
    for r, (row, ln) in enumerate(zip(rows, lineno, strict=True)):
        if len(row) != len(header):
            raise InputError(f"line {ln}: {len(row)} cells for {len(header)} columns", path=p)
        for c, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                v = float("nan")
            if not np.isfinite(v):
                what = "empty cell" if not cell.strip() else f"value {cell.strip()!r}"
                raise InputError(
                    f"line {ln}, column {header[c]}: {what} (a gap in the capture; fill or cut it)",
                    path=p,
                )
            out[r, c] = v
    return out


def check_markers(traj: MarkerTrajectory) -> None:
    """Time and unit checks (module docstring); InputError naming ``traj.source``."""
    t, P = traj.t, traj.positions  # (T,), (T, M, 3)
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise InputError(
            f"t must be strictly increasing: t[{k + 1}] = {t[k + 1]} after {t[k]}", path=traj.source
        )
    if np.any(dt > MAX_GAP_S):
        k = int(np.argmax(dt > MAX_GAP_S))
        raise InputError(
            f"time gap of {dt[k]:.3f} s after t = {t[k]} (more than {MAX_GAP_S} s between samples)",
            path=traj.source,
        )
    if not np.all(np.isfinite(P)):
        raise InputError("marker positions must be finite (NaN or inf found)", path=traj.source)
    big = float(np.max(np.abs(P))) if P.size else 0.0
    span = 0.0
    if P.shape[1] > 1:
        D = np.linalg.norm(P[:, :, None, :] - P[:, None, :, :], axis=-1)  # (T, M, M)
        span = float(D.max())
    if big > MAX_COORD_M or span > MAX_SPAN_M:
        what = f"|coordinate| up to {big:.4g}" if big > MAX_COORD_M else f"markers {span:.4g} apart"
        raise InputError(
            f"{what}: looks like millimetres; convert to metres (divide by 1000)",
            path=traj.source,
        )


def write_markers(
    path: str | os.PathLike[str], traj: MarkerTrajectory, *, force: bool = False, comment: str = ""
) -> None:
    """Write ``traj`` as a marker CSV (atomic; same input, same bytes)."""
    buf = io.StringIO()
    for line in comment.splitlines():
        buf.write(f"# {line}\n")
    buf.write(",".join(["t"] + [f"{n}_{a}" for n in traj.names for a in AXES]) + "\n")
    flat = traj.positions.reshape(traj.t.size, -1)
    for k in range(traj.t.size):
        buf.write(",".join([f"{traj.t[k]:.4f}"] + [f"{v:.5f}" for v in flat[k]]) + "\n")
    atomic_write(path, buf.getvalue(), force=force)
