"""What ``kinteach inspect`` shows: a run log's summary, recomputed from its messages.

Frame errors and interaction windows are computed from ``/frames`` and ``/interaction`` (what
the log holds, at its logging rate), so they can be checked against the summary the run stored.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kinteach.record.jsontext import finite
from kinteach.record.reader import RunLog


def interaction_windows(
    t: np.ndarray, active: np.ndarray, force: np.ndarray | None = None
) -> list[tuple[float, float, float]]:
    """Contiguous runs of ``active`` as (start, stop, force_max): start and stop are the times
    of the first and last active sample, s; force_max the largest ``force`` in the run (N, NaN
    without forces)."""
    out = []
    a = np.asarray(active, dtype=bool)  # (T,)
    if a.size == 0:
        return out
    edges = np.flatnonzero(np.diff(np.r_[0, a.astype(np.int8), 0]))  # starts, ends (excl.)
    for i0, i1 in zip(edges[0::2], edges[1::2], strict=True):
        fmax = math.nan if force is None else float(np.max(force[i0:i1]))
        out.append((float(t[i0]), float(t[i1 - 1]), fmax))
    return out


def _frame_errors(log: RunLog) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in log.frame_names():
        t, pos, ref = log.frame_trajectory(name)
        e = np.linalg.norm(pos - ref, axis=1)  # (T,), NaN without a reference
        e = e[np.isfinite(e)]
        out[name] = {
            "samples": int(t.shape[0]),
            "error_max_m": float(e.max()) if e.size else None,
            "error_rms_m": float(np.sqrt(np.mean(e**2))) if e.size else None,
            "final": [float(v) for v in pos[-1]] if t.size else None,
        }
    return out


def _interactions(log: RunLog) -> list[dict[str, Any]]:
    if "/interaction" not in log.topic_counts():
        return []
    t, msgs = log.messages("/interaction")
    frames = sorted({m["frame"] for m in msgs})
    out = []
    for frame in frames:
        idx = [i for i, m in enumerate(msgs) if m["frame"] == frame]
        act = np.array([bool(msgs[i]["active"]) for i in idx])
        f = np.array([float(msgs[i]["force_norm"]) for i in idx])
        for start, stop, fmax in interaction_windows(t[idx], act, f):
            out.append({"frame": frame, "start": start, "stop": stop, "force_max_n": fmax})
    return sorted(out, key=lambda w: (w["start"], w["frame"]))


def run_report(log: RunLog) -> dict[str, Any]:
    """A JSON-ready summary of an open run log (no NaN: missing values are None)."""
    counts = log.topic_counts()
    stored = log.summary or {}
    return finite(
        {
            "file": log.path,
            "status": log.status,
            "truncated": log.truncated,
            "duration_s": round(log.end_time, 9),
            "steps": stored.get("steps"),
            "samples": counts.get("/joint_state", 0),
            "topics": counts,
            "frames": _frame_errors(log),
            "interaction": _interactions(log),
            "metadata": dict(sorted(log.metadata.items())),
            "urdf": log.urdf_text is not None,
            "summary": log.summary,
        }
    )
