"""learn / generate / refine / show through the CLI: files in, files out, numbers checked."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from kinteach.cli.main import cli
from kinteach.demo.readers import read_demo
from kinteach.primitive import load_primitive
from kinteach.resources import data_dir

PICK = sorted((data_dir("demos") / "pick").glob("demo_*.csv"))
NEW_GOAL = sorted((data_dir("demos") / "pick_new_goal").glob("demo_*.csv"))
GOAL_TOL_M = 0.02  # the generated goal lands within the demos' goal spread plus a tremor margin


def invoke(*args: str):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def kinteach(*args: str) -> subprocess.CompletedProcess:
    """The real console entry point in a subprocess (exit codes and stderr as a shell sees them)."""
    return subprocess.run(
        [sys.executable, "-m", "kinteach", *map(str, args)], capture_output=True, text=True
    )


@pytest.fixture(scope="module")
def learned(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("learn") / "pick.json"
    res = invoke("learn", *PICK[:5], "--states", "7", "-o", out)
    assert res.exit_code == 0, res.output
    return out


def test_learn_writes_a_loadable_primitive(learned):
    """learn writes a 7-state primitive over x,y,z whose provenance names its 5 sources."""
    prim = load_primitive(learned)
    assert prim.model.n_states == 7 and prim.dims == ("x", "y", "z") and prim.frame == "ee"
    assert [s["file"] for s in prim.provenance["sources"]] == [p.name for p in PICK[:5]]
    assert all(len(s["sha256"]) == 64 for s in prim.provenance["sources"])


def test_learn_is_deterministic(tmp_path, learned):
    """The same inputs give a byte-identical primitive file."""
    again = tmp_path / "pick.json"
    assert invoke("learn", *PICK[:5], "--states", "7", "-o", again).exit_code == 0
    assert again.read_bytes() == learned.read_bytes()


def test_generate_csv_columns_and_goal(tmp_path, learned):
    """generate writes t, dims, var_*, tube_*; the goal lies near the demos' mean goal."""
    out = tmp_path / "traj.csv"
    assert invoke("generate", learned, "-o", out, "--epsilon", "0.005").exit_code == 0
    header = [ln for ln in out.read_text().splitlines() if not ln.startswith("#")][0]
    assert header == "t,x,y,z,var_x,var_y,var_z,tube_x,tube_y,tube_z"
    table = read_demo(out).data  # (T, 9): dims, var_*, tube_*
    goals = np.array([read_demo(p).data[-1] for p in PICK[:5]])
    assert np.linalg.norm(table[-1, 0:3] - goals.mean(axis=0)) < GOAL_TOL_M
    var, tube = table[:, 3:6], table[:, 6:9]
    np.testing.assert_allclose(tube, 3 * np.sqrt(var) + 0.005, rtol=1e-8, atol=1e-9)


def test_refine_lineage_and_goal_moves(tmp_path, learned):
    """refine writes revision 2 whose parent is the input's hash, and moves the goal toward the
    new demonstration; the input file is not modified."""
    before = learned.read_bytes()
    out = tmp_path / "r2.json"
    res = invoke("refine", learned, NEW_GOAL[0], "--eta", "0.6", "-o", out, "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    parent, child = load_primitive(learned), load_primitive(out)
    assert child.revision == 2 and child.parent_sha256 == parent.content_sha256
    assert summary["revision"] == 2
    assert learned.read_bytes() == before
    old_goal = parent.model.state_gaussians()[0][-1, 1:]
    new_goal = child.model.state_gaussians()[0][-1, 1:]
    target = read_demo(NEW_GOAL[0]).data[-1]
    assert np.linalg.norm(new_goal - target) < np.linalg.norm(old_goal - target)


def test_show_json(learned):
    """show --json reports the lineage and one row per state."""
    res = invoke("show", learned, "--json")
    doc = json.loads(res.stdout)
    assert doc["revision"] == 1 and len(doc["state_table"]) == 7 and doc["parent_sha256"] is None


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["learn", "missing.csv", "-o", "{out}"], "missing.csv: no such file"),
        (["learn", "{bad}", "-o", "{out}"], "strictly increasing"),
        (["learn", "{short}", "--states", "7", "-o", "{out}"], "need at least 14"),
        (["refine", "{prim}", "{short}", "--eta", "1.5", "-o", "{out}"], "--eta must be in [0, 1]"),
        (["generate", "{bad}", "-o", "{out}"], "not valid JSON"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_no_file(tmp_path, learned, args, message):
    """Bad input: exit 2, exactly one line on stderr naming the problem, no output file."""
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n0,2\n")
    short = tmp_path / "short.csv"
    short.write_text("t,x,y,z\n0,0,0,0\n0.01,1,1,1\n0.02,1,1,1\n")
    out = tmp_path / "out.json"
    subst = {"{out}": out, "{bad}": bad, "{short}": short, "{prim}": learned}
    res = kinteach(*[subst.get(a, a) for a in args])
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()


def test_refuses_to_overwrite(tmp_path, learned):
    """An existing output is kept (exit 2) unless --force."""
    out = tmp_path / "p.json"
    out.write_text("keep")
    res = kinteach("learn", *PICK[:5], "-o", out)
    assert res.returncode == 2 and "--force" in res.stderr and out.read_text() == "keep"


def test_refine_dims_updates_only_the_named_dims(tmp_path, learned):
    """--dims x,y records the updated dims and keeps z's means; an unknown name exits 2."""
    out = tmp_path / "r2.json"
    res = invoke("refine", learned, NEW_GOAL[0], "--eta", "0.6", "--dims", "x,y", "-o", out)
    assert res.exit_code == 0, res.output
    child, parent = load_primitive(out), load_primitive(learned)
    assert child.provenance["updated_dims"] == ["x", "y"]
    np.testing.assert_array_equal(child.model.means[:, :, 3], parent.model.means[:, :, 3])
    bad = kinteach(
        "refine", learned, NEW_GOAL[0], "--eta", "0.6", "--dims", "w", "-o", tmp_path / "r3.json"
    )
    assert bad.returncode == 2 and "neither a dim nor a frame" in bad.stderr


def test_learn_time_and_blend_flags_reach_the_file(tmp_path):
    """--time raw --blend eq1 writes the papers' settings into the primitive; generate --blend
    overrides the file's blend for one generation (eq. 1 steps where smooth does not)."""
    out = tmp_path / "raw.json"
    res = invoke("learn", *PICK[:5], "--states", "7", "--time", "raw", "--blend", "eq1", "-o", out)
    assert res.exit_code == 0, res.output
    prim = load_primitive(out)
    assert prim.provenance["time"]["mode"] == "raw" and prim.model.blend == "eq1"
    steps = {}
    for blend in ("eq1", "smooth"):
        csv = tmp_path / f"{blend}.csv"
        assert invoke("generate", out, "-o", csv, "--blend", blend).exit_code == 0
        X = np.loadtxt(csv, delimiter=",", comments="#", skiprows=3)[:, 1:4]
        steps[blend] = np.linalg.norm(np.diff(X, axis=0), axis=1).max()
    assert steps["smooth"] < 0.5 * steps["eq1"]
    bad = kinteach("learn", *PICK[:2], "--time", "dtw", "-o", tmp_path / "x.json")
    assert bad.returncode == 2 and "aligned" in bad.stderr


def test_refine_warns_on_stderr_when_the_demo_does_not_fit(tmp_path, learned):
    """A demo with an extra column: refine prints one warning line naming it and still
    writes the refined primitive."""
    d = read_demo(PICK[5])
    csv = tmp_path / "odd.csv"
    table = np.column_stack([d.t, d.data, np.zeros(len(d.t))])
    np.savetxt(csv, table, delimiter=",", header="t,x,y,z,gripper", comments="")
    res = kinteach("refine", learned, csv, "--eta", "0.5", "-o", tmp_path / "r.json")
    assert res.returncode == 0, res.stderr
    assert "warning:" in res.stderr and "gripper" in res.stderr
    assert (tmp_path / "r.json").is_file()
