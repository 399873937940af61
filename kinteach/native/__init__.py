"""The loop's per-step laws in C, when the extension was built (``hatch_build.py``).

Each kernel has a numpy reference implementation in the module that uses it, which runs when
the extension is missing (no C compiler at install time) or switched off with
``KINTEACH_NATIVE=0`` in the environment (read at import). ``tests/native`` checks that the two
agree to 1e-12 relative on random inputs, so a run's numbers do not depend on which one ran
beyond the last few bits.

``kernels()`` returns the extension module or None. Its functions (see ``_kernels.c``):
``log3(R, out)``, ``impedance_tau(...)``, ``observer_step(...)``, ``prioritized_solve(...)``
and the others listed there, and two types built once per run that hold views into a Pinocchio
Data: ``ContactResolver`` (the force estimator's contact link, point and force) and ``TTCCore``
(TTC's tasks, stacks, blend, speed limit and joint servo).
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

_DISABLED = os.environ.get("KINTEACH_NATIVE", "1").strip() in ("0", "off", "false", "no")


_STALE = False  # an extension was found but built from other C sources (kinteach.extension)


def _load() -> ModuleType | None:
    global _STALE
    if _DISABLED:
        return None
    from kinteach.extension import refuse_stale

    if refuse_stale(__name__ + "._kernels"):
        _STALE = True
        return None
    try:
        # by name: a compiled module, which the type checker cannot read
        return importlib.import_module(__name__ + "._kernels")
    except ImportError:
        return None


_KERNELS = _load()


def kernels() -> ModuleType | None:
    """The compiled kernels module, or None (not built, or ``KINTEACH_NATIVE=0``)."""
    return _KERNELS


def status() -> str:
    """One word for run metadata and ``--version``: ``native``, ``off``, ``stale`` or
    ``missing``."""
    if _KERNELS is not None:
        return "native"
    return "off" if _DISABLED else "stale" if _STALE else "missing"
