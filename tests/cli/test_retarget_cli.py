"""``kinteach retarget``: bad marker files exit 2 with one line; the shipped dance demo is
reproduced byte for byte and is learnable."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from kinteach.cli.main import cli
from kinteach.demo.readers import read_demo
from kinteach.resources import data_dir

DANCE = data_dir("demos") / "dance"


def _markers(tmp_path: Path) -> Path:
    p = tmp_path / "m.csv"
    res = CliRunner().invoke(cli, ["retarget", "dancer", "--duration", "3", "-o", str(p)])
    assert res.exit_code == 0, res.output
    return p


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda s: s.replace("head_x", "hed_x"), "missing markers head"),
        (lambda s: s.replace("\n0.0500,", "\n0.0400,", 1), "strictly increasing"),
        (lambda s: s.replace("\n0.0500,", "\n,", 1), "empty cell"),
    ],
)
def test_bad_marker_files_exit_2_with_one_line(tmp_path: Path, edit, needle: str) -> None:
    """Missing markers, non-increasing t and gaps: exit 2, one line naming the file, no output."""
    p = _markers(tmp_path)
    p.write_text(edit(p.read_text()))
    out = tmp_path / "demo.csv"
    res = CliRunner().invoke(cli, ["retarget", str(p), "--robot", "justin19", "-o", str(out)])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and str(p) in lines[0]
    assert not out.exists()


def test_millimetre_file_exits_2_in_a_subprocess(tmp_path: Path) -> None:
    """A capture in millimetres: the installed entry point exits 2 with one stderr line."""
    p = _markers(tmp_path)
    lines = p.read_text().splitlines()
    body = [ln for ln in lines if ln and not ln.startswith("#")]
    mm = [body[0]] + [
        ",".join([c.split(",")[0], *(f"{1000 * float(v):.2f}" for v in c.split(",")[1:])])
        for c in body[1:]
    ]
    p.write_text("\n".join(mm) + "\n")
    proc = subprocess.run(
        [sys.executable, "-m", "kinteach", "retarget", str(p), "-o", str(tmp_path / "d.csv")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "looks like millimetres; convert to metres" in proc.stderr


def test_shipped_dance_demo_is_reproduced_and_learnable(tmp_path: Path) -> None:
    """Re-running the shipped command writes demos/dance/observational.csv byte for byte, and
    ``learn --states 10 --columns r_hand.x,r_hand.y,r_hand.z`` reads it into a primitive of
    frame ``r_hand`` (the columns' frame: with ``ee``, ``run`` refused its dims)."""
    out = tmp_path / "obs.csv"
    args = ["retarget", str(DANCE / "markers.csv"), "--robot", "justin19", "-o", str(out)]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    assert out.read_bytes() == (DANCE / "observational.csv").read_bytes()
    prim = tmp_path / "x.json"
    cols = "r_hand.x,r_hand.y,r_hand.z"
    res = CliRunner().invoke(
        cli, ["learn", str(out), "--states", "10", "--columns", cols, "-o", str(prim)]
    )
    assert res.exit_code == 0, res.output
    from kinteach.demo.readers import read_demo
    from kinteach.primitive import load_primitive

    learned = load_primitive(prim)
    assert learned.frame == "r_hand"
    assert learned.model.n_states == 10 and learned.dims == tuple(cols.split(","))
    X = read_demo(out, cols.split(",")).data  # (T, 3) the right hand's path, m
    mu = learned.model.means[:, 0, 1:]  # (N, 3) the states' spatial means (M = 1; time first)
    assert np.all((mu >= X.min(axis=0) - 1e-9) & (mu <= X.max(axis=0) + 1e-9))
    # the states follow the hand along the motion: each mean is near the path it was learned from
    dist = np.linalg.norm(X[None, :, :] - mu[:, None, :], axis=2).min(axis=1)  # (N,) m
    assert dist.max() < 0.05


def test_mcap_output_is_a_run_log_of_the_right_hand(tmp_path: Path) -> None:
    """``-o DEMO.mcap`` writes a run log whose demo (read_run_demo) is the right hand's
    trajectory, equal to the CSV's r_hand columns."""
    from kinteach.record import RunLog, read_run_demo

    p = _markers(tmp_path)
    csv_out, mcap_out = tmp_path / "d.csv", tmp_path / "d.mcap"
    for out in (csv_out, mcap_out):
        res = CliRunner().invoke(cli, ["retarget", str(p), "-o", str(out)])
        assert res.exit_code == 0, res.output
    log = RunLog.open(mcap_out)
    assert log.status == "ok" and log.metadata["frame"] == "r_hand"
    demo = read_run_demo(mcap_out)
    ref = read_demo(csv_out, ["r_hand.x", "r_hand.y", "r_hand.z"])
    assert demo.data.shape == ref.data.shape
    assert abs(demo.data - ref.data).max() < 1e-5
