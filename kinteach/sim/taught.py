"""The taught motion of a run as demonstration CSVs (``kinteach run --demo-out`` and
``--nullspace-demo-out``/``--frame-demo-out``).

Columns: ``t`` [s], the frame's dims (its position, m, world frame; the primitive's dim names
for a driven frame, else ``x, y, z``), and ``interaction``: 1 while the applied teacher force
*at that frame* exceeds f_i (the run summary's ``interaction`` windows of the frame, which the
loop measures every step), else 0. ``kinteach.demo.readers`` reads it as the interaction mask
and ``kinteach refine`` uses it as the correction window. Sampled at the run's log rate
(100 Hz by default). Written atomically; same run, same bytes.

Sources: the primitive frame's samples come with the result (``RunResult.taught``); any other
frame (the null-space frame, or e.g. ``elbow`` of a run without a null-space primitive, to learn
a first elbow primitive) is read back from the run log, so it needs ``-o FILE`` (not ``-``).

Time: ``t`` from the run's start, except after a start set by touch (TTC ``wait_for_touch``
``start``/``both``): then ``t`` counts from the primitive's start (``ttc.touch.primitive_t0`` in
the summary) and the waiting before it is left out, so the demo lines up with the primitive.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from typing import Any

from kinteach.errors import InputError
from kinteach.fileio import atomic_write

_T_TOL = 1e-6  # s: window bounds are rounded to 1 us in the summary


def frame_mask(t: Sequence[float], windows: Sequence[Mapping[str, Any]], frame: str) -> list[int]:
    """1 where ``t`` (s) lies in one of ``frame``'s interaction windows (summary entries
    ``{frame, start, stop}``), else 0."""
    spans = [(w["start"], w["stop"]) for w in windows if w["frame"] == frame]
    return [int(any(a - _T_TOL <= ti <= b + _T_TOL for a, b in spans)) for ti in t]


def taught_frame(
    result: Any, frame: str | None = None, *, log_path: Any = None, columns: Sequence[str] = ()
) -> dict[str, Any]:
    """The motion of ``frame`` (default: the primitive's) as a ``RunResult.taught``-like mapping
    ``{t, columns, positions, interaction, frame}`` with that frame's own mask.

    Raises:
        InputError: the frame is not the primitive's and there is no log file to read it from,
            or the log has no such frame.
    """
    taught = result.taught
    frame = str(frame or taught["frame"])
    if frame == taught["frame"]:
        t, pos = list(taught["t"]), list(taught["positions"])
        cols = tuple(columns) or tuple(taught["columns"])
    else:
        if log_path is None or log_path == "-":
            raise InputError(
                f"the motion of frame {frame!r} is read back from the run log; "
                "write the log to a file (-o RUN.mcap), not to stdout"
            )
        from kinteach.record import RunLog

        ts, P, _ = RunLog.open(log_path).frame_trajectory(frame)
        t, pos = ts.tolist(), [tuple(p) for p in P.tolist()]
        cols = tuple(columns) or ("x", "y", "z")
    summary = result.summary
    mask = frame_mask(t, summary.get("interaction", []), frame)
    t0 = float(((summary.get("ttc") or {}).get("touch") or {}).get("primitive_t0") or 0.0)
    if t0 > 0.0:
        keep = [i for i, ti in enumerate(t) if ti >= t0 - _T_TOL]
        t = [round(t[i] - t0, 9) for i in keep]
        pos, mask = [pos[i] for i in keep], [mask[i] for i in keep]
    return {"t": t, "columns": cols, "positions": pos, "interaction": mask, "frame": frame}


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
