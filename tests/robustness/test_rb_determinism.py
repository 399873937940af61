"""Determinism: every command's outputs are byte-identical across repeated runs and across
PYTHONHASHSEED values (0, 1, random).

One driver process per hash seed runs the whole chain through the CLI (in-process, CliRunner):
demos synth, learn, generate, refine, show --json, run (MCAP, --demo-out, --json), inspect
--json, plot (PNG), retarget; the driver prints the SHA-256 of every output. The run summary's
``realtime_factor`` (wall-clock) is the one field left out.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import rb_helpers as rb

DRIVER = r"""
import hashlib, json, sys
from pathlib import Path
from click.testing import CliRunner
from kinteach.cli.main import cli
import os
os.chdir(sys.argv[1])  # relative names: outputs that echo a path (inspect's "file") compare
root, markers = Path("."), sys.argv[2]
def k(*args):
    res = CliRunner().invoke(cli, [str(a) for a in args])
    assert res.exit_code == 0, (args, res.stderr, res.exception)
    return res.stdout
k("demos", "synth", "--kind", "p2p", "--count", "2", "--seed", "3", "--start", "-0.5,0.1,0.4",
  "--goal", "-0.5,0.3,0.3", "-o", root / "demos")
demos = sorted((root / "demos").glob("*.csv"))
k("learn", *demos, "--states", "4", "-o", root / "p.json")
k("generate", root / "p.json", "-o", root / "g.csv")
k("refine", root / "p.json", demos[0], "--eta", "0.6", "-o", root / "r.json")
(root / "show.json").write_text(k("show", root / "r.json", "--json"))
summary = json.loads(k("run", "--robot", "lwr4", "--primitive", root / "p.json", "--controller",
                       "position", "--duration", "1.0", "-o", root / "run.mcap",
                       "--demo-out", root / "run_demo.csv", "--json"))
summary.pop("realtime_factor", None)
(root / "run.json").write_text(json.dumps(summary, sort_keys=True))
(root / "inspect.json").write_text(k("inspect", root / "run.mcap", "--json"))
k("plot", root / "p.json", *demos, "-o", root / "p.png")
k("retarget", markers, "-o", root / "retarget.csv")
out = {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
       for p in sorted(root.rglob("*")) if p.is_file()}
print(json.dumps(out))
"""


def _chain(tmp: Path, hashseed: str, markers: Path) -> dict[str, str]:
    tmp.mkdir()
    env = {**os.environ, "PYTHONHASHSEED": hashseed, "CI": "1", "MPLBACKEND": "Agg"}
    res = subprocess.run(
        [sys.executable, "-c", DRIVER, str(tmp), str(markers)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_outputs_byte_identical_across_runs_and_hash_seeds(seeds, tmp_path: Path) -> None:
    """The same commands give the same bytes: twice with PYTHONHASHSEED=0, then 1 and random."""
    results = []
    for i, s in enumerate(["0", "0", "1", "random"]):
        results.append((s, _chain(tmp_path / f"h{i}", s, seeds["markers"])))
    first = results[0][1]
    assert len(first) >= 11, sorted(first)
    for s, r in results[1:]:
        diff = sorted(k for k in first if r.get(k) != first[k])
        assert not diff, f"PYTHONHASHSEED={s}: outputs differ: {diff}"
    for name in sorted(first):
        rb.record("determinism", name, "PYTHONHASHSEED 0, 0, 1, random", "byte-identical")
