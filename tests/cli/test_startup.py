"""Start-up: an impedance ``kinteach run`` imports none of scipy's slow parts (each of
scipy.linalg, scipy.interpolate costs ~0.2-0.3 s of import, more than the run's own work)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SLOW = ("scipy.interpolate", "scipy.optimize", "scipy.special")
# the numpy laws (KINTEACH_NATIVE=0, no compiler) solve with scipy.linalg's LAPACK: the C
# kernels do not need it
SLOW_WITH_KERNELS = ("scipy.linalg",)


def test_an_impedance_run_imports_no_slow_scipy_module(tmp_path: Path) -> None:
    argv = [sys.executable, "-X", "importtime", "-m", "kinteach", "run", "--robot", "lwr4",
            "--primitive", str(ROOT / "primitives" / "pick.json"), "--controller", "impedance",
            "--duration", "0.02", "-o", str(tmp_path / "r.mcap")]  # fmt: skip
    res = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    imported = {line.rsplit("|", 1)[-1].strip() for line in res.stderr.splitlines() if "|" in line}
    assert "kinteach.control.impedance" in imported  # the run did import its controller
    from kinteach import native

    slow = set(SLOW) | (set(SLOW_WITH_KERNELS) if native.status() == "native" else set())
    assert not imported & slow, sorted(imported & slow)
