"""Demonstration readers: CSV, NPZ and kinteach run logs (MCAP), per docs/design.md 3.2.

CSV: optional ``#`` comment lines, then a header; column ``t`` (seconds, strictly increasing)
and numeric columns. A column named ``interaction`` (0/1, as ``kinteach run --demo-out``
writes it) is read as the interaction mask, not as data. NPZ: arrays ``t`` (T,), ``data`` (T, D),
``columns`` (D,) strings, optional ``mask`` (T,); loaded with ``allow_pickle=False``. MCAP: the
trajectory of the run's primitive frame and its interaction mask (``kinteach.record``), or a
ROS 2 bag's topic (``kinteach.demo.ros2bag``).
Every problem raises ``InputError`` naming the file, and the line or column where it can.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError
from kinteach.limits import (
    MAX_CSV_BYTES,
    MAX_DEMO_SAMPLES,
    MAX_DIMS,
    MAX_LINE_BYTES,
    check_count,
    check_npz_members,
    check_regular,
    check_text_file,
    check_time_gaps,
    excerpt,
)

MASK_COLUMN = "interaction"
SUFFIXES = (".csv", ".npz", ".mcap")


def read_demo(
    path: str | os.PathLike[str],
    columns: Sequence[str] | None = None,
    *,
    primitive: Any = None,
    topic: str | None = None,
    link: str | None = None,
) -> Demo:
    """Read one demonstration; ``columns`` selects (and orders) the data columns.

    ``primitive``: the primitive the demo is for (``refine``); a run log then yields that
    primitive's dims (a multi-frame primitive: every frame's position and rotation vector with
    the primitive's orientation references, ``kinteach.record.read_run_demo``). CSV and NPZ
    files ignore it. ``topic`` (and ``link`` for a TF topic): the topic of a ROS 2 bag
    (``kinteach.demo.ros2bag``); an MCAP file is read as a bag when it is one."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(
            f"unknown demonstration format {suffix or '(no suffix)'!r}; allowed: .csv, .npz, .mcap",
            path=p,
        )
    if not p.exists():
        raise InputError("no such file", path=p)
    if p.is_dir():
        raise InputError("is a folder, expected a demonstration file", path=p)
    check_regular(p, "demonstration")
    if suffix == ".csv":
        demo = _read_csv(p)
    elif suffix == ".npz":
        demo = _read_npz(p)
    else:
        from kinteach.demo.ros2bag import is_ros2_bag, read_ros2_bag

        if topic is not None or is_ros2_bag(p):
            if topic is None:
                raise InputError("is a ROS 2 bag: choose a topic with --topic", path=p)
            demo = read_ros2_bag(p, topic, link)
        else:
            from kinteach.record import read_run_demo  # MCAP support is heavy; import on demand

            demo = read_run_demo(p, primitive=primitive)
    _check_time(demo.t, p)
    if columns is not None:
        missing = [c for c in columns if c not in demo.columns]
        if missing:
            raise InputError(
                f"no column {missing[0]!r}; available: {', '.join(demo.columns)}", path=p
            )
        demo = demo.select(tuple(columns))
    return demo


def read_demos(
    paths: Sequence[str | os.PathLike[str]],
    columns: Sequence[str] | None = None,
    *,
    topic: str | None = None,
    link: str | None = None,
) -> list[Demo]:
    """Read several demos that must share their column names (else InputError naming both)."""
    demos = [read_demo(p, columns, topic=topic, link=link) for p in paths]
    first = demos[0]
    for d in demos[1:]:
        if d.columns != first.columns:
            only_first = sorted(set(first.columns) - set(d.columns))
            only_this = sorted(set(d.columns) - set(first.columns))
            what = (
                f"columns {list(d.columns)} differ from {Path(first.source).name}'s "
                f"{list(first.columns)}"
            )
            if only_first or only_this:
                what += f" (missing {only_first}, extra {only_this})"
            else:
                what += " (same names, different order; use --columns)"
            raise InputError(what, path=d.source)
    return demos


def _check_time(t: np.ndarray, p: Path) -> None:
    if t.size < 2:
        raise InputError(f"has {t.size} sample(s); a demonstration needs at least 2", path=p)
    dt = np.diff(t)
    bad = np.flatnonzero(~(dt > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(
            f"t must be strictly increasing; sample {i} has t={float(t[i])!r} after "
            f"t={float(t[i - 1])!r}",
            path=p,
        )
    check_time_gaps(t, p)


def _read_csv(p: Path) -> Demo:
    check_text_file(p, "CSV demo", max_bytes=MAX_CSV_BYTES, max_line_bytes=MAX_LINE_BYTES,
                    max_lines=MAX_DEMO_SAMPLES + 1000)  # fmt: skip
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError("is not UTF-8 text; expected a CSV demonstration", path=p) from None
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", path=p) from None
    lines = text.splitlines()
    n = 0
    while n < len(lines) and (not lines[n].strip() or lines[n].lstrip().startswith("#")):
        n += 1
    if n == len(lines):
        raise InputError("has no header line (expected e.g. 't,x,y,z')", path=p)
    header = [h.strip() for h in lines[n].split(",")]
    check_count(len(header) - 1, MAX_DIMS + 1, "columns besides 't'", p)
    header_line = n + 1
    if "t" not in header:
        raise InputError(f"has no 't' column; header is {excerpt(lines[n].strip())}", path=p)
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise InputError(f"column {excerpt(dup)} appears twice in the header", path=p)
    if any(not h for h in header):
        raise InputError(f"header has an empty column name: {excerpt(lines[n].strip())}", path=p)
    rows: list[list[str]] = []
    line_no: list[int] = []
    for k in range(n + 1, len(lines)):
        s = lines[k].strip()
        if not s or s.startswith("#"):
            continue
        cells = s.split(",")
        if len(cells) != len(header):
            raise InputError(
                f"line {k + 1} has {len(cells)} cells, the header (line {header_line}) has "
                f"{len(header)}",
                path=p,
            )
        rows.append(cells)
        line_no.append(k + 1)
    if not rows:
        raise InputError("has a header but no data rows", path=p)
    try:
        values = np.array(rows, dtype=float)  # (T, C)
    except ValueError:
        values = None
    if values is None:
        for r, cells in enumerate(rows):
            for c, cell in enumerate(cells):
                try:
                    float(cell)
                except ValueError:
                    raise InputError(
                        f"line {line_no[r]}, column {excerpt(header[c])}: {excerpt(cell.strip())} "
                        "is not a number",
                        path=p,
                    ) from None
        raise InputError("has cells that are not numbers", path=p)  # pragma: no cover
    bad = ~np.isfinite(values)
    if bad.any():
        r, c = (int(i) for i in np.argwhere(bad)[0])
        raise InputError(
            f"line {line_no[r]}, column {excerpt(header[c])}: {excerpt(rows[r][c].strip())} "
            "is not finite (NaN and inf are not allowed)",
            path=p,
        )
    t = values[:, header.index("t")]
    data_cols = [h for h in header if h not in ("t", MASK_COLUMN)]
    if not data_cols:
        raise InputError("has no data columns besides 't'", path=p)
    data = values[:, [header.index(h) for h in data_cols]]
    mask = None
    if MASK_COLUMN in header:
        m = values[:, header.index(MASK_COLUMN)]
        if not np.all((m == 0) | (m == 1)):
            raise InputError(f"column {MASK_COLUMN!r} must hold only 0 and 1", path=p)
        mask = m.astype(bool)
    return Demo(t=t, data=data, columns=tuple(data_cols), source=str(p), mask=mask)


def _read_npz(p: Path) -> Demo:
    with open(p, "rb") as f:
        if f.read(4) != b"PK\x03\x04":
            raise InputError("is not a readable .npz archive (not a zip file)", path=p)
    check_npz_members(p)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise InputError(f"is not a readable .npz archive ({e})", path=p) from None
    except ValueError:  # object arrays need pickle: refused
        raise InputError(
            "holds object arrays, which need pickle; kinteach refuses them", path=p
        ) from None
    for key in ("t", "data", "columns"):
        if key not in arrays:
            raise InputError(
                f"has no array {key!r}; an NPZ demo needs 't' (T,), 'data' (T, D), 'columns' (D,)",
                path=p,
            )
    t, data, cols = arrays["t"], arrays["data"], arrays["columns"]
    if cols.dtype.kind not in "US" or cols.ndim != 1:
        raise InputError("array 'columns' must be a 1-D array of strings", path=p)
    columns = tuple(str(c) for c in cols.tolist())
    if t.ndim != 1:
        raise InputError(f"array 't' must be 1-D, got shape {t.shape}", path=p)
    if data.ndim != 2 or data.shape != (t.shape[0], len(columns)):
        raise InputError(
            f"array 'data' must have shape (T={t.shape[0]}, D={len(columns)}), got {data.shape}",
            path=p,
        )
    if t.dtype.kind not in "iuf" or data.dtype.kind not in "iuf":
        raise InputError("arrays 't' and 'data' must be numeric", path=p)
    if len(set(columns)) != len(columns):
        raise InputError("array 'columns' has duplicate names", path=p)
    if not columns:
        raise InputError("has no data columns ('columns' is empty)", path=p)
    reserved = [c for c in columns if c in ("t", MASK_COLUMN) or not c.strip()]
    if reserved:
        raise InputError(
            f"array 'columns' holds {reserved[0]!r}; t and the mask are arrays of their own",
            path=p,
        )
    t = t.astype(float)
    data = data.astype(float)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(data))):
        raise InputError("arrays 't' and 'data' must be finite (no NaN or inf)", path=p)
    mask = None
    if "mask" in arrays:
        m = arrays["mask"]
        if m.shape != t.shape:
            raise InputError(f"array 'mask' must have shape {t.shape}, got {m.shape}", path=p)
        if m.dtype.kind not in "biuf" or not np.all((m == 0) | (m == 1)):
            raise InputError("array 'mask' must hold only 0 and 1 (or booleans)", path=p)
        mask = m.astype(bool)
    return Demo(t=t, data=data, columns=columns, source=str(p), mask=mask)
