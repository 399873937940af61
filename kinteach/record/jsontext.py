"""The run log's JSON text: deterministic ``dumps`` and the pieces its templates are built of.

The writer's topic methods build their JSON from %-templates whose pieces are made here; each
gives the bytes ``dumps`` gives for the same value (sorted keys, ``float.__repr__``, non-finite
numbers as ``null``), which tests/record checks. ``floats`` turns an array-like into the flat
list of Python floats the templates and the wire records take.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

_encode = json.JSONEncoder(
    sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False
).encode


def finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value


def dumps(payload: Mapping[str, Any]) -> bytes:
    """Deterministic compact JSON bytes (sorted keys, repr floats, NaN/inf -> null)."""
    try:
        return _encode(payload).encode("utf-8")
    except ValueError:  # a NaN or inf somewhere: the slow path
        return _encode(finite(payload)).encode("utf-8")


def floats(x: Any) -> list[float]:
    """A flat list of Python floats from an array-like."""
    tx = type(x)
    if tx is np.ndarray and x.dtype == F64:
        return x.ravel().tolist()
    if tx is list or tx is tuple:
        try:
            return list(map(float, x))
        except TypeError:  # nested: numpy flattens it below
            pass
    return np.asarray(x, dtype=float).ravel().tolist()


F64 = np.dtype(np.float64)


_frepr = float.__repr__  # what json writes for a float (np.float64 included)
#: A JSON string literal (ensure_ascii=False, as ``dumps``).
json_string = json.encoder.encode_basestring


def json_array(values: list[float]) -> str:
    """JSON array of Python floats, non-finite ones as null (as ``dumps``)."""
    s = ",".join(map(_frepr, values))
    if "n" in s:  # nan, inf, -inf: their repr is the only float repr with an "n"
        s = ",".join(_frepr(v) if math.isfinite(v) else "null" for v in values)
    return "[" + s + "]"


def json_number(value: float) -> str:
    """JSON number of a Python float, null if non-finite."""
    r = _frepr(value)
    return "null" if "n" in r else r


def float_slots(n: int) -> str:
    """``n`` comma-separated ``%r`` slots (a JSON array body of n floats, once formatted)."""
    return ",".join(["%r"] * n)


def all_finite(values: list[float]) -> bool:
    """Whether every value is finite (their sum is; a finite sum that overflows says no)."""
    s = sum(values)
    return s - s == 0.0


def template_literal(literal: str) -> str:
    """A JSON literal safe inside a %-template."""
    return literal.replace("%", "%%")


def json_opt_array(x: Any) -> str:
    return "null" if x is None else json_array(floats(x))


def json_opt_number(x: Any) -> str:
    return "null" if x is None else json_number(float(x))


def json_opt_string(x: str | None) -> str:
    return "null" if x is None else json_string(x)


def opt_floats(x: Any) -> list[float] | None:
    return None if x is None else floats(x)
