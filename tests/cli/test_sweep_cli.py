"""``kinteach sweep`` through the CLI: exit 2 on a bad spec, the JSON summary, a rerun skips."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from kinteach.cli.main import cli

sys.path.insert(0, str(Path(__file__).parents[1] / "sweep"))
from sweep_helpers import write_spec


def invoke(*args: object):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_bad_spec_exits_2_with_one_line_naming_the_key(tmp_path) -> None:
    """An unknown run option in [grid] exits 2 with one line naming the file and the key, and
    creates no output folder."""
    spec = write_spec(tmp_path, "stiffness = [1.0, 2.0]")
    res = invoke("sweep", spec, "-o", tmp_path / "out")
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "spec.toml" in lines[0] and "grid.stiffness" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_json_summary_counts_ran_and_skipped(tmp_path) -> None:
    """--json prints the counts; the same command again runs nothing and skips every task."""
    spec = write_spec(tmp_path, "f-s = [10.0, 15.0]")
    first = json.loads(
        invoke("sweep", spec, "-o", tmp_path / "out", "--jobs", "1", "--json").stdout
    )
    again = json.loads(invoke("sweep", spec, "-o", tmp_path / "out", "--json").stdout)
    assert (first["tasks"], first["ran"], first["skipped"]) == (2, 2, 0)
    assert (again["ran"], again["skipped"], again["statuses"]) == (0, 2, {"ok": 2})


def test_help_and_spec_loading_import_no_engine() -> None:
    """``kinteach sweep --help``, ``kinteach render --help`` and loading a sweep's modules
    import neither Dask nor MuJoCo nor imageio (they are imported where they are used)."""
    import subprocess

    code = (
        "import sys\n"
        "from kinteach.cli.main import main\n"
        "import kinteach.sweep.spec, kinteach.sweep.runner, kinteach.render\n"
        "for cmd in ('sweep', 'render'):\n"
        "    try:\n"
        "        main([cmd, '--help'])\n"
        "    except SystemExit:\n"
        "        pass\n"
        "heavy = ('distributed', 'dask', 'mujoco', 'imageio', 'pinocchio')\n"
        "print(sorted(m for m in heavy if m in sys.modules), file=sys.stderr)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stderr.strip().splitlines()[-1] == "[]"


@pytest.mark.slow
def test_progress_bar_on_a_terminal_only(tmp_path) -> None:
    """On a terminal the sweep draws a progress bar (terminal control sequences on stderr);
    with CI set, or stderr not a terminal, it draws none."""
    import os
    import pty
    import subprocess

    spec = write_spec(tmp_path, "f-s = [10.0]")

    def stderr_on_tty(ci: bool) -> bytes:
        main, child = pty.openpty()
        env = {k: v for k, v in os.environ.items() if k != "CI"} | ({"CI": "1"} if ci else {})
        cmd = [sys.executable, "-m", "kinteach", "sweep", str(spec), "-o", str(tmp_path / "o"),
               "--jobs", "1"]  # fmt: skip
        subprocess.run(cmd, stderr=child, stdout=subprocess.DEVNULL, env=env, check=True)
        os.close(child)
        out = b""
        while True:
            try:
                chunk = os.read(main, 65536)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
        os.close(main)
        return out

    assert b"\x1b[" in stderr_on_tty(ci=False)
    assert b"\x1b[" not in stderr_on_tty(ci=True)
    res = subprocess.run([sys.executable, "-m", "kinteach", "sweep", str(spec), "-o",
                          str(tmp_path / "o")], capture_output=True, check=True)  # fmt: skip
    assert b"\x1b[" not in res.stderr
