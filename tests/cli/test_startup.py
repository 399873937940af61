"""Start-up: an impedance ``kinteach run`` imports none of scipy's slow parts (each of
scipy.linalg, scipy.interpolate costs ~0.2-0.3 s of import, more than the run's own work), nor
PyOpenGL (``MUJOCO_GL=egl`` makes ``import mujoco`` import it: only the rendering commands set
it), nor the modules it does not use (the gates, the run-log readers, refinement); and it sets up
with the garbage collector paused (kinteach.cli.startup), in the console script's process only."""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SLOW = ("scipy.interpolate", "scipy.optimize", "scipy.special")
# the numpy laws (KINTEACH_NATIVE=0, no compiler) solve with scipy.linalg's LAPACK: the C
# kernels do not need it
SLOW_WITH_KERNELS = ("scipy.linalg",)


# not used by a run without --fail-if: imported only where needed (kinteach/hmm, kinteach/record);
# learning and refinement among them
UNUSED = ("kinteach.gates", "kinteach.record.reader", "kinteach.hmm.incremental",
          "kinteach.hmm.batch", "kinteach.sim.multiframe", "OpenGL")  # fmt: skip


def _imported(argv: list[str], env: dict[str, str]) -> set[str]:
    """The modules the command imported (``-X importtime``), after checking it succeeded."""
    res = subprocess.run([sys.executable, "-X", "importtime", "-m", "kinteach", *argv],
                         capture_output=True, text=True, timeout=120, env=env)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    return {line.rsplit("|", 1)[-1].strip() for line in res.stderr.splitlines() if "|" in line}


def _no_display() -> dict[str, str]:
    """The environment of a machine without a display, where kinteach itself picks the GL."""
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MUJOCO_GL")}


def test_an_impedance_run_imports_no_slow_scipy_module(tmp_path: Path) -> None:
    imported = _imported(
        ["run", "--robot", "lwr4", "--primitive", str(ROOT / "primitives" / "pick.json"),
         "--controller", "impedance", "--duration", "0.02", "-o", str(tmp_path / "r.mcap")],
        _no_display(),
    )  # fmt: skip
    assert "kinteach.control.impedance" in imported  # the run did import its controller
    from kinteach import native

    slow = set(SLOW) | (set(SLOW_WITH_KERNELS) if native.status() == "native" else set())
    assert not imported & slow, sorted(imported & slow)
    unused = {m for m in imported if m.split(".")[0] == "OpenGL" or m in UNUSED}
    assert not unused, sorted(unused)


def test_the_render_command_picks_egl_without_a_display(tmp_path: Path) -> None:
    """The control of the test above: ``kinteach render`` sets MUJOCO_GL=egl before MuJoCo
    loads, so the same check sees PyOpenGL's EGL imported there."""
    log = tmp_path / "r.mcap"
    _imported(["run", "--robot", "lwr4", "--primitive", str(ROOT / "primitives" / "pick.json"),
               "--controller", "impedance", "--duration", "0.02", "-o", str(log)],
              _no_display())  # fmt: skip
    imported = _imported(["render", str(log), "-o", str(tmp_path / "strip.png")], _no_display())
    assert "OpenGL.EGL" in imported
    assert (tmp_path / "strip.png").stat().st_size > 0


# Runs a 0.1 s impedance run through the console script's entry or through the CLI itself (as a
# test or a program calling it would), counting the collector's passes per generation.
COUNTING = """
import gc, json, sys
passes = [0, 0, 0]
gc.callbacks.append(lambda phase, info: phase == "start"
                    and passes.__setitem__(info["generation"], passes[info["generation"]] + 1))
if sys.argv[1] == "entry":
    from kinteach.cli.entry import main
else:
    from kinteach.cli.main import main
try:
    main(sys.argv[2:])
except SystemExit as e:
    assert e.code == 0, e.code
print(json.dumps({"passes": passes, "frozen": gc.get_freeze_count(), "on": gc.isenabled()}))
"""


def _collector(way: str, tmp_path: Path) -> dict:
    log = tmp_path / f"{way}.mcap"
    argv = ["run", "--robot", "lwr4", "--primitive", str(ROOT / "primitives" / "pick.json"),
            "--controller", "impedance", "--duration", "0.1", "-o", str(log)]  # fmt: skip
    res = subprocess.run([sys.executable, "-c", COUNTING, way, *argv], capture_output=True,
                         text=True, timeout=120, env=_no_display())  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout.splitlines()[-1])


def test_the_console_script_sets_a_run_up_without_collecting(tmp_path: Path) -> None:
    """Through the entry, the set-up's objects are frozen and no full pass runs; through the CLI
    alone (the control: the process is not the console script's) the collector is left as it
    was, and it makes a full pass and ~3x the young ones while the run sets up."""
    own, other = _collector("entry", tmp_path), _collector("cli", tmp_path)
    assert own["on"] and other["on"]  # on again after the set-up, and never touched
    assert own["frozen"] > 10_000, own
    assert other["frozen"] == 0, other
    assert own["passes"][2] == 0, own
    assert other["passes"][2] >= 1, other
    assert 2 * sum(own["passes"]) < sum(other["passes"]), (own, other)


def test_setting_up_pauses_then_freezes_and_resumes() -> None:
    """In a process of its own (as the console script's), even when the set-up fails."""
    code = """
import gc
from kinteach.cli.startup import own_process, setting_up
own_process()
try:
    with setting_up():
        assert not gc.isenabled()
        garbage = [[] for _ in range(1000)]
        raise ValueError
except ValueError:
    pass
assert gc.isenabled() and gc.get_freeze_count() >= 1000, gc.get_freeze_count()
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr


def test_setting_up_leaves_a_process_not_its_own_alone() -> None:
    from kinteach.cli.startup import setting_up

    frozen = gc.get_freeze_count()
    with setting_up():
        assert gc.isenabled()
    assert gc.isenabled()
    assert gc.get_freeze_count() == frozen
