"""``kinteach inspect`` and the report behind it, on the reference run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from runlog_fixture import DT, PUSH, STEPS, write_run

from kinteach.cli.main import cli
from kinteach.record import RunLog
from kinteach.record.report import interaction_windows, run_report

TIME_TOL = 1e-9  # s, ns log timestamps


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("inspect") / "run.mcap"
    write_run(p)
    return p


def test_report_by_hand(run: Path) -> None:
    """Errors of ee are 10 mm everywhere; the elbow push is one window from 1.0 s to the last
    active sample 1.99 s at 20 N; elbow has no reference (None, not NaN)."""
    r = run_report(RunLog.open(run))
    assert r["status"] == "ok" and r["steps"] == STEPS and r["samples"] == STEPS
    assert r["duration_s"] == pytest.approx((STEPS - 1) * DT, abs=TIME_TOL)
    ee = r["frames"]["ee"]
    assert ee["error_max_m"] == pytest.approx(0.01) and ee["error_rms_m"] == pytest.approx(0.01)
    assert r["frames"]["elbow"]["error_max_m"] is None
    (w,) = r["interaction"]
    assert w["frame"] == "elbow" and w["force_max_n"] == 20.0
    assert w["start"] == pytest.approx(PUSH[0], abs=TIME_TOL)
    assert w["stop"] == pytest.approx(PUSH[1] - DT, abs=TIME_TOL)


def test_interaction_windows_edges() -> None:
    """Windows touching both ends of the series and a single-sample window are found."""
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    got = interaction_windows(t, [True, False, True, False, True], [5, 0, 7, 0, 9])
    assert got == [(0.0, 0.0, 5.0), (2.0, 2.0, 7.0), (4.0, 4.0, 9.0)]
    assert interaction_windows([], []) == []


def test_cli_json_and_table(run: Path) -> None:
    """--json prints one JSON document equal to run_report; the table goes to stderr."""
    runner = CliRunner()
    res = runner.invoke(cli, ["inspect", str(run), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc == json.loads(json.dumps(run_report(RunLog.open(run))))
    assert doc["topics"]["/tf"] == STEPS
    res = runner.invoke(cli, ["inspect", str(run)])
    assert res.exit_code == 0
    assert res.stdout == ""
    assert "status ok" in res.stderr and "/joint_state" in res.stderr and "elbow" in res.stderr


def test_cli_bad_file_exit_2(tmp_path: Path) -> None:
    """A non-MCAP file exits 2 with one line naming it."""
    bad = tmp_path / "bad.mcap"
    bad.write_text("not mcap")
    res = CliRunner().invoke(cli, ["inspect", str(bad)])
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.mcap" in lines[0] and "not an MCAP file" in lines[0]
