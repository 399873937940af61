"""The taught motion of a run as a demonstration CSV (``kinteach run --demo-out``).

Columns: ``t`` [s] from the run's start, the primitive's dims (its frame's position, m, world
frame), and ``interaction`` (1 while the applied teacher force at any frame exceeds f_i, else 0;
``kinteach.demo.readers`` reads it as the interaction mask). Sampled at the run's log rate
(100 Hz by default). Written atomically; same run, same bytes.
"""

from __future__ import annotations

import io
import os
from typing import Any

from kinteach.fileio import atomic_write


def taught_csv(taught: Any) -> str:
    """The CSV text of a ``RunResult.taught`` mapping."""
    cols = list(taught["columns"])
    out = io.StringIO()
    out.write(f"# kinteach run: taught motion of frame {taught['frame']}\n")
    out.write(",".join(["t", *cols, "interaction"]) + "\n")
    for t, p, m in zip(taught["t"], taught["positions"], taught["interaction"], strict=True):
        out.write(f"{t!r},{p[0]!r},{p[1]!r},{p[2]!r},{int(m)}\n")
    return out.getvalue()


def write_taught_csv(taught: Any, path: str | os.PathLike[str], *, force: bool) -> None:
    """Write the taught motion CSV atomically (InputError if it exists without ``force``)."""
    atomic_write(path, taught_csv(taught), force=force)
