"""One sweep task, run where a worker is (a local pool process or a Dask worker).

``execute(payload)`` writes the task's run log, summary (and changed teach script, refined
primitives) into its folder ``runs/<id>/`` and returns the task's result row as plain data. It
never raises for a task's own failure: a diverged run, bad input met only at run time or a bug
in one configuration is a row with its status (``ok``, ``diverged``, ``error``, ``failed``), so
one bad task never ends a sweep.

Row fields: ``index``, ``id``, ``status``, ``cause`` (one line or None), ``summary`` (the run's
summary without timing), ``refine`` (eta -> numbers) and ``timing`` (wall-clock numbers only:
``realtime_factor``, ``run_s``, ``task_s``).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

TIMING_KEYS = ("realtime_factor",)  # summary keys that measure the machine, not the run
TEACH_FILE = "teach.toml"
LOG_FILE = "run.mcap"
SUMMARY_FILE = "summary.json"


def execute(payload: dict[str, Any]) -> dict[str, Any]:
    """Run one task (see the module docstring)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    t0 = time.perf_counter()
    out = Path(payload["dir"])
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {}
    cause = None
    run_s = None
    try:
        summary, run_s = _run(payload, out)
        status = str(summary.get("status", "ok"))
    except _Diverged as e:
        status, cause, summary, run_s = "diverged", e.cause, e.summary, e.run_s
    except Exception as e:
        from kinteach.errors import KinteachError

        status = "error" if isinstance(e, KinteachError) else "failed"
        text = str(e).splitlines()[0] if str(e) else ""
        cause = text if status == "error" else f"{type(e).__name__}: {text}"
    refine: dict[str, Any] = {}
    if payload["refine_eta"] and status == "ok":
        refine = _refine(payload, out)
    timing = {k: summary.pop(k) for k in TIMING_KEYS if k in summary}
    timing["run_s"] = run_s
    timing["task_s"] = time.perf_counter() - t0
    return {
        "index": payload["index"],
        "id": payload["id"],
        "status": status,
        "cause": None if cause is None else cause.replace(str(out), f"runs/{payload['id']}"),
        "summary": summary,
        "refine": refine,
        "timing": timing,
    }


class _Diverged(Exception):  # noqa: N818 - a control-flow carrier, not an error kind
    def __init__(self, cause: str, summary: dict[str, Any], run_s: float | None) -> None:
        super().__init__(cause)
        self.cause, self.summary, self.run_s = cause, summary, run_s


def _run(payload: dict[str, Any], out: Path) -> tuple[dict[str, Any], float]:
    from kinteach.errors import DivergenceError
    from kinteach.fileio import atomic_write
    from kinteach.record import open_run_log
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare
    from kinteach.sweep.options import run_config
    from kinteach.sweep.teach_fields import teach_document, teach_overridden_script

    options = payload["options"]
    script = None
    if payload["teach"]:
        src = options["teach-script"]
        text = teach_overridden_script(teach_document(src), payload["teach"], src)
        script = out / TEACH_FILE
        atomic_write(script, text, force=True)
    setup = prepare(run_config(options, teach_script=None if script is None else str(script)))
    t = time.perf_counter()
    try:
        # one process per task already: the log is written here, not from a log process
        with open_run_log(
            out / LOG_FILE, force=True, metadata=setup.metadata,
            urdf_text=setup.robot.urdf_text, background=False,
        ) as log:  # fmt: skip
            result = simulate(setup, log)
    except DivergenceError as e:
        res = getattr(e, "result", None)
        summary = dict(res.summary) if res is not None else {"status": "diverged"}
        _write_summary(out, summary)
        raise _Diverged(str(e).splitlines()[0], summary, time.perf_counter() - t) from None
    run_s = time.perf_counter() - t
    summary = json.loads(json.dumps(dict(result.summary)))
    _write_summary(out, summary)
    return summary, run_s


def _write_summary(out: Path, summary: dict[str, Any]) -> None:
    from kinteach.fileio import atomic_write

    text = json.dumps(summary, sort_keys=True, indent=1, allow_nan=False) + "\n"
    atomic_write(out / SUMMARY_FILE, text, force=True)


def _refine(payload: dict[str, Any], out: Path) -> dict[str, Any]:
    """Each eta's refinement of the primitive from this run's log: the refined file
    ``refined_eta<eta>.json`` and its numbers (states updated, goal shift in m)."""
    import numpy as np

    from kinteach.demo.readers import read_demo
    from kinteach.primitive import load_primitive, save_primitive
    from kinteach.primitive.ops import refine_primitive

    prim = load_primitive(payload["options"]["primitive"])
    demo = read_demo(str(out / LOG_FILE), primitive=prim)
    rows: dict[str, Any] = {}
    for eta in payload["refine_eta"]:
        key = f"eta_{eta:g}"
        try:
            new, report = refine_primitive(prim, demo, eta=eta, window="auto")
        except Exception as e:
            rows[key] = {"status": f"{type(e).__name__}: {str(e).splitlines()[0][:120]}"}
            continue
        save_primitive(new, out / f"refined_{key}.json", force=True)
        goal_old = np.asarray(prim.model.means)[-1, 0, 1:]  # (D,) last state
        goal_new = np.asarray(new.model.means)[-1, 0, 1:]
        rows[key] = {
            "status": "ok",
            "updated_states": len(report.updated_states),
            "goal_shift_m": float(np.linalg.norm(goal_new - goal_old)),
        }
    return rows
