"""Tests of ``kinteach demos synth``."""

from __future__ import annotations

from click.testing import CliRunner

from kinteach.cli.main import cli
from kinteach.demo.readers import read_demo
from kinteach.resources import data_dir


def _run(*args: str):
    return CliRunner().invoke(cli, ["demos", "synth", *args])


def test_writes_demos_that_read_back(tmp_path):
    """The command writes COUNT CSV files into a new folder, each a readable x,y,z demo."""
    out = tmp_path / "new" / "pick"
    res = _run("--kind", "pick", "--count", "2", "--seed", "0", "-o", str(out))
    assert res.exit_code == 0, res.output
    files = sorted(out.iterdir())
    assert [f.name for f in files] == ["demo_00.csv", "demo_01.csv"]
    assert read_demo(files[0]).columns == ("x", "y", "z")


def test_refuses_overwrite_then_force(tmp_path):
    """A second run exits 2 with one line and leaves the files; --force rewrites them."""
    assert _run("--count", "1", "-o", str(tmp_path)).exit_code == 0
    before = (tmp_path / "demo_00.csv").read_bytes()
    res = _run("--count", "1", "--seed", "5", "-o", str(tmp_path))
    assert res.exit_code == 2
    assert "exists" in res.output and len(res.output.strip().splitlines()) == 1
    assert (tmp_path / "demo_00.csv").read_bytes() == before
    assert _run("--count", "1", "--seed", "5", "--force", "-o", str(tmp_path)).exit_code == 0
    assert (tmp_path / "demo_00.csv").read_bytes() != before


def test_bad_input_exit_2(tmp_path):
    """p2p without a goal, a malformed point and an unreachable lift are input errors (exit 2)
    that write nothing."""
    for args in (
        ("--kind", "p2p", "--start", "0,0,0.5"),
        ("--start", "1,2"),
        ("--start", "0,0,0.5"),  # pick start above its lift
        ("--count", "0"),
    ):
        res = _run(*args, "-o", str(tmp_path / "x"))
        assert res.exit_code == 2, (args, res.output)
        assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())


def test_p2p(tmp_path):
    """--kind p2p with --start/--goal writes demos that end near the goal."""
    res = _run("--kind", "p2p", "--start", "0.4,0,0.4", "--goal=0.4,0.3,0.2", "-o", str(tmp_path))
    assert res.exit_code == 0, res.output
    d = read_demo(tmp_path / "demo_04.csv")
    assert abs(d.data[-1, 1] - 0.3) < 0.01


def test_shipped_demos_are_reproducible(tmp_path):
    """demos/pick and demos/pick_new_goal are exactly what their documented commands write."""
    for folder, extra in (
        ("pick", ("--count", "10", "--seed", "0")),
        ("pick_new_goal", ("--goal=-0.5,0.006,0.027", "--count", "3", "--seed", "1")),
    ):
        out = tmp_path / folder
        assert _run("--kind", "pick", *extra, "-o", str(out)).exit_code == 0
        shipped = data_dir("demos") / folder
        names = sorted(p.name for p in shipped.glob("*.csv"))
        assert names == sorted(p.name for p in out.iterdir())
        for name in names:
            assert (shipped / name).read_bytes() == (out / name).read_bytes(), name


def test_help_has_an_example():
    """--help shows a worked example."""
    res = _run("--help")
    assert res.exit_code == 0 and "kinteach demos synth --kind pick" in res.output
