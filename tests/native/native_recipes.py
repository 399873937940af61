"""Shared by tests/native: the primitive recipes of tests/sim/conftest.py, loaded as a module
(a conftest cannot be imported by name from another folder)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

_CACHE: list[ModuleType] = []


def sim_recipes() -> ModuleType:
    """tests/sim/conftest.py (``home_ee_position``, ``line_primitive``, ...), loaded once."""
    if not _CACHE:
        path = Path(__file__).resolve().parents[1] / "sim" / "conftest.py"
        spec = importlib.util.spec_from_file_location("sim_conftest", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _CACHE.append(mod)
    return _CACHE[0]


def push_run(tmp: Path, controller: str, duration: float, start: float, cutoff_hz: float):
    """A ``RunConfig`` of the lwr4 on a 3 cm line primitive with a 20 N downward push on the EE
    from ``start`` [s] through a 2nd-order filter of ``cutoff_hz`` [Hz]."""
    import numpy as np

    from kinteach.sim.config import RunConfig

    h = sim_recipes()
    p0 = h.home_ee_position()
    prim = h.line_primitive(p0, p0 + np.array([0.03, -0.03, 0.02]), duration=duration)
    script = tmp / "push.toml"
    script.write_text(
        f'[[force]]\nframe = "ee"\nstart = {start!r}\ndirection = [0.0, 0.0, -1.0]\n'
        f"magnitude = 20.0\nfilter = {{ order = 2, cutoff_hz = {cutoff_hz!r} }}\n"
    )
    return RunConfig("lwr4", prim, controller=controller, teach_script=script, duration=duration)
