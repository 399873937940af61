"""Tests of ``kinteach plot``: inputs by extension, PNG out, exit codes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner

from kinteach.cli.main import cli
from kinteach.hmm.model import HMM
from kinteach.primitive import Primitive, save_primitive
from kinteach.resources import data_dir

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PICK = sorted((data_dir("demos") / "pick").glob("demo_*.csv"))


def _hand_model() -> HMM:
    """Three states along the pick motion: start, lifted middle, goal (t first, then x, y, z)."""
    mu = np.array([[1.0, -0.25, -0.45, 0.15], [5.0, -0.42, -0.15, 0.3], [9.0, -0.6, 0.14, 0.03]])
    Sigma = np.array([np.diag([1.0, 1e-4, 1e-4, 1e-4])] * 3)
    A = np.array([[0.99, 0.01, 0.0], [0.0, 0.99, 0.01], [0.0, 0.0, 1.0]])
    return HMM(np.eye(3)[0], A, np.ones((3, 1)), mu[:, None], Sigma[:, None], 0.01)


@pytest.fixture
def lineage(tmp_path):
    """Two primitive files, revision 1 and 2."""
    p1 = Primitive(_hand_model(), ("x", "y", "z"), units=("m", "m", "m"), name="pick")
    p2 = dataclasses.replace(p1, revision=2, parent_sha256="0" * 64)
    a, b = tmp_path / "pick.json", tmp_path / "pick.r2.json"
    save_primitive(p1, a)
    save_primitive(p2, b)
    return a, b


def invoke(*args):
    return CliRunner().invoke(cli, ["plot", *map(str, args)])


def test_primitives_and_demos(tmp_path, lineage):
    """Primitives and demos (positional and --demos) give a PNG and exit 0."""
    out = tmp_path / "p.png"
    res = invoke(*lineage, PICK[0], "--demos", PICK[1], "-o", out)
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_demos_only(tmp_path):
    """Demos alone are drawn by their own columns."""
    out = tmp_path / "d.png"
    assert invoke(*PICK[:3], "-o", out).exit_code == 0
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_run_log(tmp_path):
    """A .mcap run log (here 1 s of an ee frame written by RunLogWriter) is drawn as a run."""
    from kinteach.record import open_run_log

    log, out = tmp_path / "r.mcap", tmp_path / "r.png"
    with open_run_log(str(log), metadata={"robot": "lwr4", "frame": "ee"}) as w:
        for i in range(51):
            t = i * 0.02
            ref = [-0.4, 0.1 * t, 0.2]
            w.frames(t, {"ee": ([-0.4, 0.1 * t - 0.001, 0.2], [1, 0, 0, 0], ref, [1, 0, 0, 0])})
    res = invoke(log, "-o", out)
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == PNG_SIGNATURE


@pytest.mark.parametrize(
    "case",
    ["unknown suffix", "missing file", "not png", "mcap mixed", "nothing", "bad method"],
)
def test_bad_input_exit_2_no_output(tmp_path, lineage, case):
    """Bad inputs exit 2 (kinteach's errors with one line naming the problem) and leave no
    output file."""
    out = tmp_path / "x.png"
    junk = tmp_path / "notes.txt"
    junk.write_text("hello\n")
    args = {
        "unknown suffix": (junk, "-o", out),
        "missing file": (tmp_path / "nope.json", "-o", out),
        "not png": (lineage[0], "-o", tmp_path / "x.jpg"),
        "mcap mixed": (lineage[0], tmp_path / "r.mcap", "-o", out),
        "nothing": ("-o", out),
        "bad method": (lineage[0], "--method", "spline", "-o", out),
    }[case]
    res = invoke(*args)
    assert res.exit_code == 2, res.output
    if case == "bad method":  # a click usage error: click's own usage message
        assert "spline" in res.output
    else:  # kinteach's InputError: one line
        (line,) = res.output.strip().splitlines()
        assert line.startswith("kinteach: error:")
    assert not out.exists() and not (tmp_path / "x.jpg").exists()


def test_refuses_overwrite_without_force(tmp_path, lineage):
    """An existing output is kept (exit 2) unless --force."""
    out = tmp_path / "p.png"
    out.write_bytes(b"old")
    assert invoke(lineage[0], "-o", out).exit_code == 2
    assert out.read_bytes() == b"old"
    assert invoke(lineage[0], "-o", out, "--force").exit_code == 0
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_help_has_an_example():
    """--help shows worked examples."""
    res = invoke("--help")
    assert res.exit_code == 0 and "kinteach plot primitives/pick.json" in res.output
