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
