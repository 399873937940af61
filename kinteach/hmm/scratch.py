"""Per-thread scratch arrays for the E-step's temporaries.

EM calls the same shapes every iteration; a fresh large array costs a page fault per 4 kB, so
the temporaries that never leave a function are kept per thread between calls and dropped at
the end of an EM run (``release_scratch``).
"""

from __future__ import annotations

import threading

import numpy as np

#: Scratch arrays up to this many float64 values are kept per thread between calls.
SCRATCH_MAX = 1 << 20
_SCRATCH = threading.local()


def scratch(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """An uninitialised float64 array for temporaries that never leave the calling function,
    reused by the next call with the same name in this thread (fresh above SCRATCH_MAX)."""
    if int(np.prod(shape)) > SCRATCH_MAX:
        return np.empty(shape)
    arrays = _SCRATCH.__dict__.setdefault("arrays", {})
    a = arrays.get(name)
    if a is None or a.shape != shape:
        a = arrays[name] = np.empty(shape)
    return a


def release_scratch() -> None:
    """Drop this thread's scratch arrays (at the end of an EM run)."""
    _SCRATCH.__dict__.pop("arrays", None)
