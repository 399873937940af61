"""``run_sweep`` on the local pool: the table, a failing task as a row, resuming after a kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from sweep_helpers import write_spec

from kinteach.sweep import load_sweep_spec, run_sweep
from kinteach.sweep.results import read_results_csv

GRID_2X2 = '"teach.force.0.magnitude" = [12.0, 500.0]\nf-s = [10.0, 15.0]'
KILL_TIMEOUT_S = 120.0  # s to wait for the first finished tasks of the killed sweep (2 cores)


@pytest.mark.slow
def test_local_sweep_table_has_a_row_per_task_with_its_status(tmp_path) -> None:
    """Four tasks give four rows in task order with their parameters; the 500 N tasks diverged
    and are rows, not the sweep's end; numbers are flattened; timing columns come last; a
    second sweep into another folder gives the same table but for the timing columns."""
    spec = load_sweep_spec(write_spec(tmp_path, GRID_2X2))
    report = run_sweep(spec, tmp_path / "a", jobs=2)
    assert (report.tasks, report.ran, report.skipped) == (4, 4, 0)
    assert report.statuses == {"ok": 2, "diverged": 2}
    rows = read_results_csv(report.results_csv)
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]
    assert [r["teach.force.0.magnitude"] for r in rows] == ["12.0", "12.0", "500.0", "500.0"]
    assert [r["f-s"] for r in rows] == ["10.0", "15.0", "10.0", "15.0"]
    assert [r["status"] for r in rows] == ["ok", "ok", "diverged", "diverged"]
    assert float(rows[0]["frames.ee.error_max_m"]) > 0.0
    columns = list(rows[0])
    timing = [c for c in columns if c.startswith("timing.")]
    assert "timing.realtime_factor" in timing and columns[-len(timing) :] == timing
    assert "realtime_factor" not in columns
    assert (tmp_path / "a" / "summary.png").stat().st_size > 1000
    assert len((tmp_path / "a" / "results.jsonl").read_text().splitlines()) == 4
    again = run_sweep(spec, tmp_path / "b", jobs=1)
    assert read_results_csv(again.results_csv, timing=False) == read_results_csv(
        report.results_csv, timing=False
    )


def _rows(out) -> dict[str, tuple[int, int]]:
    """Finished tasks' row files: id -> (inode, mtime in ns)."""
    found = {}
    for p in (out / "runs").glob("*/row.json"):
        st = p.stat()
        found[p.parent.name] = (st.st_ino, st.st_mtime_ns)
    return found


@pytest.mark.slow
def test_killed_sweep_resumes_without_redoing_finished_tasks(tmp_path) -> None:
    """A sweep killed (SIGKILL to it and its workers) after some tasks finished, run again,
    skips exactly those (their row files untouched), runs the rest, and gives the table of an
    uninterrupted sweep."""
    spec_path = write_spec(tmp_path, "f-s = [8.0, 10.0, 12.0, 14.0, 16.0, 18.0]")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "kinteach", "sweep", str(spec_path), "-o", str(out), "--jobs", "1"]
    proc = subprocess.Popen(cmd, start_new_session=True, stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    try:
        while len(_rows(out)) < 2 and time.monotonic() - t0 < KILL_TIMEOUT_S:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = _rows(out)
    assert 1 <= len(before) < 6, f"{len(before)} tasks had finished at the kill"
    report = run_sweep(load_sweep_spec(spec_path), out, jobs=1)
    assert (report.skipped, report.ran) == (len(before), 6 - len(before))
    after = _rows(out)
    assert {k: after[k] for k in before} == before
    fresh = run_sweep(load_sweep_spec(spec_path), tmp_path / "fresh", jobs=1)
    assert read_results_csv(report.results_csv, timing=False) == read_results_csv(
        fresh.results_csv, timing=False
    )
