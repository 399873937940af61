"""Every documented command runs as written (kinteach.cli.examples): each ``kinteach`` line of
the commands' ``--help`` texts, the README, ``docs/*.md`` and ``demos/dance/README.md``, run in
order per source in a temporary folder holding copies of the shipped files (demos/, primitives/,
teach/, robots/, examples/), must exit 0, unless its text marks it illustrative. An output that
names a shipped file is removed first (the command regenerates it; kinteach refuses to
overwrite)."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

from kinteach.cli.examples import Example, command_helps, help_examples, markdown_examples

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ("demos", "primitives", "teach", "robots", "examples")
TIMEOUT_S = 600


def _sources() -> dict[str, list[Example]]:
    by: dict[str, list[Example]] = defaultdict(list)
    for name, text in command_helps():
        for e in help_examples(name, text):
            by[e.source].append(e)
    for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
              ROOT / "demos" / "dance" / "README.md"]:  # fmt: skip
        for e in markdown_examples(p):
            by[str(p.relative_to(ROOT))].append(e)
    return dict(by)


SOURCES = _sources()


def test_every_source_has_examples() -> None:
    """Every command's --help carries a worked example (groups' subcommands included)."""
    names = {name for name, _ in command_helps() if name}
    groups = {"demos", "experiment", "retarget", "robots"}
    missing = sorted(n for n in names - groups if f"kinteach {n} --help" not in SOURCES)
    assert not missing, missing


def _outputs(line: str) -> list[str]:
    """The files a command line writes: its ``-o``/``--output`` values and a ``>`` target."""
    toks = shlex.split(line)
    outs = [toks[i + 1] for i, t in enumerate(toks[:-1]) if t in ("-o", "--output", ">")]
    return [o for o in outs if o != "-"]


@pytest.mark.slow
@pytest.mark.parametrize("source", sorted(SOURCES))
def test_documented_examples_run(source: str, tmp_path: Path) -> None:
    """Each example of ``source`` exits 0 when run as written, in order."""
    for d in SHIPPED:
        if (ROOT / d).is_dir():
            shutil.copytree(ROOT / d, tmp_path / d)
    env = dict(os.environ, CI="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    for e in SOURCES[source]:
        if e.illustrative:
            continue
        for out in _outputs(e.line):
            p = tmp_path / out
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
        r = subprocess.run(
            ["bash", "-c", e.line], cwd=tmp_path, env=env, capture_output=True, text=True,
            timeout=TIMEOUT_S,
        )  # fmt: skip
        assert r.returncode == 0, f"{source}: {e.line}\nexit {r.returncode}\n{r.stderr[-2000:]}"
