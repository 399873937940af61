"""Shared pieces of the sweep tests: a spec writer over the shipped pick primitive and a
short push, and a worker function that dies once (a lost worker)."""

from __future__ import annotations

import os
from pathlib import Path

from kinteach.resources import data_dir

RUN_S = 0.2  # s of sim per task: every property below shows in 200 steps, and it keeps CI fast
PUSH = (
    'name = "push"\n[[force]]\nframe = "ee"\nstart = 0.05\ndirection = [0.0, 0.0, -1.0]\n'
    "magnitude = 12.0\n"
)


def write_spec(folder: Path, grid: str, extra: str = "", base: str = "") -> Path:
    """A spec in ``folder`` (with the push script beside it) whose [grid] is ``grid``."""
    (folder / "push.toml").write_text(PUSH)
    prim = data_dir("primitives") / "pick.json"
    text = (
        f'name = "test sweep"\n{extra}\n[base]\nrobot = "lwr4"\nprimitive = "{prim}"\n'
        f'controller = "ttc"\nteach-script = "push.toml"\nduration = {RUN_S}\n{base}\n'
        f"[grid]\n{grid}\n"
    )
    spec = folder / "spec.toml"
    spec.write_text(text)
    return spec


def die_once(payload: dict) -> dict:
    """Kill this worker process the first time task 1 runs (a marker file remembers), else
    run the task: a worker lost mid-task."""
    from kinteach.sweep.worker import execute

    marker = Path(payload["dir"]).parent / "died.marker"
    if payload["index"] == 1 and not marker.exists():
        marker.parent.mkdir(parents=True, exist_ok=True)  # task 1 may run before task 0
        marker.write_text("died")
        os._exit(9)
    return execute(payload)


def always_die(payload: dict) -> dict:
    """A task that kills its worker every time."""
    os._exit(9)


def echo(payload: dict) -> dict:
    """A task that returns at once (for the engines' bookkeeping)."""
    return {"index": payload["index"], "id": payload["id"], "status": "ok", "cause": None,
            "summary": {}, "refine": {}, "timing": {}}  # fmt: skip
