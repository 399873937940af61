"""A sweep's results table: one row per task, in task order.

Each finished task's row is kept in ``runs/<id>/row.json`` (written once, atomically, by the
process that drives the sweep: its presence is what makes a task finished). ``write_results``
streams those files twice, for the column set and then the rows, so the table costs the
memory of one row however many tasks there are.

Columns of ``results.csv``: ``index``, ``id``, the varied parameters (spec order), ``status``,
``cause``, the run summary's numbers flattened with dots (``frames.ee.error_max_m``,
``interaction.0.force_max_n``, ``frames.ee.final.2``; booleans as ``true``/``false``), the
refinements' (``refine.eta_0.6.goal_shift_m``) and last the ``timing.*`` columns, the only
ones that differ between two runs of the same sweep (wall-clock: ``timing.realtime_factor``,
``timing.run_s``, ``timing.task_s``).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from kinteach.fileio import atomic_output

ROW_FILE = "row.json"
FIRST = ("index", "id")
STATUS = ("status", "cause")


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """Numbers and booleans of a nested summary as ``dotted.path -> value`` (strings and
    nulls dropped: they are not what a table of results compares)."""
    out: dict[str, Any] = {}
    if isinstance(value, Mapping):
        for k, v in value.items():
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}{i}."))
    elif isinstance(value, bool | int | float):
        out[prefix[:-1]] = value
    elif isinstance(value, str) and prefix.startswith("refine.") and prefix.endswith("status."):
        out[prefix[:-1]] = value
    return out


def flat_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """A row as its CSV cells by column name."""
    cells: dict[str, Any] = {k: row[k] for k in FIRST}
    cells.update({f"{k}": v for k, v in row["params"]})
    cells.update({k: row[k] for k in STATUS})
    cells.update(flatten({k: v for k, v in row["summary"].items() if k != "status"}))
    cells.update(flatten({"refine": row["refine"]}))
    cells.update(flatten({"timing": row["timing"]}))
    return cells


def read_row(path: Path) -> dict[str, Any] | None:
    """A task's row, or None if it is missing or unreadable (a task to run again)."""
    try:
        row = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and "status" in row else None


def write_row(path: Path, row: Mapping[str, Any]) -> None:
    from kinteach.fileio import atomic_write

    atomic_write(path, json.dumps(row, sort_keys=True, allow_nan=True) + "\n", force=True)


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)
    return str(v)


def write_results(
    out_dir: Path, rows: Callable[[], Iterable[Mapping[str, Any]]], parameters: Iterable[str]
) -> tuple[Path, Path]:
    """Write ``results.csv`` and ``results.jsonl`` from ``rows()`` (called twice, each time
    an iterator over the rows in task order)."""
    params = list(parameters)
    metrics: set[str] = set()
    for row in rows():
        metrics.update(k for k in flat_row(row) if k not in (*FIRST, *STATUS, *params))
    timing = sorted(k for k in metrics if k.startswith("timing."))
    refine = sorted(k for k in metrics if k.startswith("refine."))
    summary = sorted(metrics - set(timing) - set(refine))
    columns = [*FIRST, *params, *STATUS, *summary, *refine, *timing]
    csv_path, jsonl_path = out_dir / "results.csv", out_dir / "results.jsonl"
    with (
        atomic_output(csv_path, force=True, mode="w") as fc,
        atomic_output(jsonl_path, force=True, mode="w") as fj,
    ):
        w = csv.writer(fc, lineterminator="\n")
        w.writerow(columns)
        for row in rows():
            cells = flat_row(row)
            w.writerow([_cell(cells.get(c)) for c in columns])
            doc = dict(row)
            doc["params"] = dict(row["params"])
            fj.write(json.dumps(doc, sort_keys=True, allow_nan=True) + "\n")
    return csv_path, jsonl_path


def read_results_csv(path: str | Path, *, timing: bool = True) -> list[dict[str, str]]:
    """``results.csv`` as dicts (``timing=False`` drops the ``timing.*`` columns)."""
    text = Path(path).read_text(encoding="utf-8")
    rows = list(csv.DictReader(io.StringIO(text)))
    if not timing:
        rows = [{k: v for k, v in r.items() if not k.startswith("timing.")} for r in rows]
    return rows
