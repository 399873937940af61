"""Start-up: an impedance ``kinteach run`` imports none of scipy's slow parts (each of
scipy.linalg, scipy.interpolate costs ~0.2-0.3 s of import, more than the run's own work), nor
PyOpenGL (``MUJOCO_GL=egl`` makes ``import mujoco`` import it: only the rendering commands set
it), nor the modules it does not use (the gates, the run-log readers, refinement)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SLOW = ("scipy.interpolate", "scipy.optimize", "scipy.special")
# the numpy laws (KINTEACH_NATIVE=0, no compiler) solve with scipy.linalg's LAPACK: the C
# kernels do not need it
SLOW_WITH_KERNELS = ("scipy.linalg",)


# not used by a run without --fail-if: imported only where needed (kinteach/hmm, kinteach/record)
UNUSED = ("kinteach.gates", "kinteach.record.reader", "kinteach.hmm.incremental",
          "kinteach.sim.multiframe", "OpenGL")  # fmt: skip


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
