"""The loop's per-step laws in C, when the extension was built (``hatch_build.py``).

Each kernel has a numpy reference implementation in the module that uses it, which runs when
the extension is missing (no C compiler at install time) or switched off with
``KINTEACH_NATIVE=0`` in the environment (read at import). ``tests/native`` checks that the two
agree to 1e-12 relative on random inputs, so a run's numbers do not depend on which one ran
beyond the last few bits.

``kernels()`` returns the extension module or None. ``numpy_only()`` is the public switch for
tests and comparisons: inside it ``kernels()`` returns None, so every controller, estimator and
writer built there binds its numpy form (each binds one form when it is built or reset, never
per step). Its functions (see ``_kernels.c``):
``log3(R, out)``, ``impedance_tau(...)``, ``observer_step(...)``, ``prioritized_solve(...)``
and the others listed there, and two types built once per run that hold views into a Pinocchio
Data: ``ContactResolver`` (the force estimator's contact link, point and force) and ``TTCCore``
(TTC's tasks, stacks, blend, speed limit and joint servo).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Iterator
from contextlib import contextmanager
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


_SWITCHED_OFF = 0  # depth of numpy_only() blocks


def kernels() -> ModuleType | None:
    """The compiled kernels module, or None (not built, ``KINTEACH_NATIVE=0``, or inside
    ``numpy_only()``)."""
    return None if _SWITCHED_OFF else _KERNELS


@contextmanager
def numpy_only() -> Iterator[None]:
    """Within the block, ``kernels()`` is None: what is built (or reset) there uses the numpy
    forms, the reference the kernels are tested against. Objects built before keep the form
    they bound."""
    global _SWITCHED_OFF
    _SWITCHED_OFF += 1
    try:
        yield
    finally:
        _SWITCHED_OFF -= 1


def status() -> str:
    """One word for run metadata and ``--version``: ``native``, ``off``, ``stale`` or
    ``missing``."""
    if _KERNELS is not None:
        return "off" if _SWITCHED_OFF else "native"
    return "off" if _DISABLED else "stale" if _STALE else "missing"
