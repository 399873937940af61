"""kinteach's Python API: the README's "From Python" section runs as written, and the API is
the CLI's twin (same primitive from arrays as from the CLI's files)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

import kinteach

ROOT = Path(__file__).resolve().parents[1]


def readme_python_section() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## From Python", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
    return code


def test_the_readme_section_runs(tmp_path: Path) -> None:
    """The README's code runs from the repository root's data and writes what it says."""
    code = readme_python_section().replace(
        '"primitives/pick.json"', repr(str(ROOT / "primitives" / "pick.json"))
    )
    env = {**os.environ, "MPLBACKEND": "Agg"}
    argv = [sys.executable, "-c", code]
    res = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    status, err = res.stdout.split()
    assert status == "ok" and 0.0 <= float(err) < 0.05
    r2 = kinteach.load_primitive(tmp_path / "reach.r2.json")
    assert r2.revision == 2 and r2.dims == ("x", "y", "z")
    log = kinteach.read_run_log(tmp_path / "run.mcap")
    assert log.status == "ok" and log.series("/frames")["frames.ee.pos"].shape[1] == 3


def test_import_kinteach_stays_cheap() -> None:
    """``import kinteach`` imports no numpy and none of the API's modules until a name is used."""
    code = (
        "import sys, kinteach; heavy = [m for m in ('numpy', 'kinteach.api', 'mujoco') "
        "if m in sys.modules]; kinteach.learn; print(heavy, 'kinteach.api' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["[]", "True"]


def test_arrays_and_files_give_the_same_primitive(tmp_path: Path) -> None:
    """Learning from (t, X) arrays equals learning from the same demos written as CSV files
    (the CLI's path), and the API does not mutate its inputs."""
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 101)
    noise = 1e-3 * rng.standard_normal((3, 101, 3))
    demos = [
        (t, np.stack([t, np.sin(t + 0.1 * k), 0 * t + k * 0.01], 1) + noise[k]) for k in range(3)
    ]
    before = [X.copy() for _, X in demos]
    paths = []
    for k, (tk, X) in enumerate(demos):
        p = tmp_path / f"d{k}.csv"
        np.savetxt(
            p, np.column_stack([tk, X]), delimiter=",", header="t,x,y,z", comments="", fmt="%.17g"
        )
        paths.append(p)
    a = kinteach.learn(demos, states=3)
    b = kinteach.learn(paths, states=3)
    np.testing.assert_allclose(a.model.means, b.model.means, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(a.model.transition, b.model.transition)
    assert all(np.array_equal(X, X0) for (_, X), X0 in zip(demos, before, strict=True))
    traj = kinteach.generate(a, dt=0.02)
    assert traj.mean.shape == traj.tube.shape == (len(traj.t), 3)
