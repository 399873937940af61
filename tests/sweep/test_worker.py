"""``execute``: one task's files and row; a task's failure is its row's status."""

from __future__ import annotations

import json

from sweep_helpers import write_spec

from kinteach.record import RunLog
from kinteach.sweep.spec import load_sweep_spec
from kinteach.sweep.tasks import iter_tasks
from kinteach.sweep.worker import execute


def _payloads(tmp_path, grid: str, extra: str = "") -> list[dict]:
    spec = load_sweep_spec(write_spec(tmp_path, grid, extra))
    return [t.payload(str(tmp_path / "runs")) for t in iter_tasks(spec)]


def test_ok_task_writes_its_log_summary_and_teach_script(tmp_path) -> None:
    """An ok task leaves its run log (status ok), its summary and the teach script with the
    swept field set; the row's timing holds the wall-clock numbers and the summary none."""
    (payload,) = _payloads(tmp_path, '"teach.force.0.magnitude" = [7.5]', "refine = {eta = [0.5]}")
    row = execute(payload)
    d = tmp_path / "runs" / payload["id"]
    assert row["status"] == "ok" and row["cause"] is None
    assert RunLog.open(d / "run.mcap").status == "ok"
    assert json.loads((d / "summary.json").read_text())["duration_s"] == 0.2
    assert "magnitude = 7.5" in (d / "teach.toml").read_text()
    assert "realtime_factor" not in row["summary"] and row["timing"]["realtime_factor"] > 0
    assert row["refine"]["eta_0.5"]["status"] == "ok"
    assert (d / "refined_eta_0.5.json").is_file()


def test_diverging_and_bad_tasks_are_rows(tmp_path) -> None:
    """A 500 N push diverges and a negative drawn magnitude is bad input: both come back as
    rows (``diverged`` with the run's summary, ``error`` with a cause naming the key), no
    exception."""
    big, neg = _payloads(tmp_path, '"teach.force.0.magnitude" = [500.0]')[0], None
    neg = dict(big, teach={"teach.force.0.magnitude": -3.0}, id="neg", dir=str(tmp_path / "neg"))
    a, b = execute(big), execute(neg)
    assert a["status"] == "diverged" and "diverged" in a["cause"]
    assert a["summary"]["steps"] < 200
    assert b["status"] == "error" and "magnitude" in b["cause"] and b["summary"] == {}
    assert str(tmp_path) not in b["cause"]  # causes name runs/<id>, not this folder
