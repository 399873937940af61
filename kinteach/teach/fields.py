"""Checked reading of TOML tables: every error names the file and the key.

Shared by teach scripts (``kinteach.teach.script``) and scenes (``kinteach.sim.scene``). A
``Table`` wraps one parsed TOML table with its key path (``force[0]``); its getters check type
and range and raise ``InputError("<file>: force[0].magnitude: must be ..., got -3")``. ``finish``
rejects keys nobody asked for, so a typo (``stifness``) is an error, not a silent default.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any, Literal, NoReturn, overload

from kinteach.checks import is_finite_number
from kinteach.errors import InputError
from kinteach.limits import EXCERPT_CHARS, MAX_TOML_BYTES, check_size

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; InputError (naming the file) if it is missing or malformed."""
    p = Path(path)
    check_size(p, MAX_TOML_BYTES, "TOML file")
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", path=p) from e
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise InputError("is not UTF-8 text", path=p) from e
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"malformed TOML: {e}", path=p) from e
    except RecursionError:
        raise InputError("malformed TOML: nested too deeply", path=p) from None
    except ValueError as e:  # tomllib's int() of a number beyond 4300 digits
        raise InputError(f"malformed TOML: {str(e)[:80]}", path=p) from None


def _show(value: object) -> str:
    """A value as it appears in messages (TOML-like, short)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Table:
    """One TOML table under key path ``where`` of file ``path``, read key by key."""

    def __init__(self, data: object, where: str, path: str | Path) -> None:
        self.path = path
        self.where = where
        if not isinstance(data, Mapping):
            self.fail(where, f"must be a table, got {_show(data)}")
        self.data: Mapping[str, Any] = data
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        """The full key path of ``name`` (``force[0].magnitude``)."""
        return f"{self.where}.{name}" if self.where else name

    def fail(self, key: str, message: str) -> NoReturn:
        """Raise InputError for ``key`` (a key path longer than ``limits.EXCERPT_CHARS`` is
        cut, so a hostile key is never echoed whole)."""
        if len(key) > EXCERPT_CHARS:
            key = key[: EXCERPT_CHARS - 3] + "..."
        raise InputError(f"{key}: {message}", path=self.path)

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str) -> Any:
        self.used.add(name)
        return self.data[name]

    def string(
        self, name: str, default: str | None = None, *, choices: Collection[str] | None = None
    ) -> str:
        """A string; from ``choices`` when given. Required when ``default`` is None."""
        if name not in self.data:
            if default is None:
                self.fail(self.key(name), "is required")
            return default  # type: ignore[return-value]
        v = self.raw(name)
        if not isinstance(v, str):
            self.fail(self.key(name), f"must be a string, got {_show(v)}")
        if choices is not None and v not in choices:
            allowed = ", ".join(sorted(choices))
            self.fail(self.key(name), f"unknown value {_show(v)}; allowed: {allowed}")
        return v

    @overload
    def number(
        self,
        name: str,
        default: float,
        *,
        lo: float = ...,
        hi: float = ...,
        unit: str = ...,
        lo_open: bool = ...,
        required: bool = ...,
    ) -> float: ...
    @overload
    def number(
        self,
        name: str,
        default: None = None,
        *,
        lo: float = ...,
        hi: float = ...,
        unit: str = ...,
        lo_open: bool = ...,
        required: Literal[True] = True,
    ) -> float: ...
    @overload
    def number(
        self,
        name: str,
        default: None = None,
        *,
        lo: float = ...,
        hi: float = ...,
        unit: str = ...,
        lo_open: bool = ...,
        required: bool,
    ) -> float | None: ...
    def number(
        self,
        name: str,
        default: float | None = None,
        *,
        lo: float = -math.inf,
        hi: float = math.inf,
        unit: str = "",
        lo_open: bool = False,
        required: bool = True,
    ) -> float | None:
        """A finite number in [lo, hi] (``(lo, hi]`` with ``lo_open``); ints are accepted.

        Missing: ``default`` if given, else None when ``required`` is False, else an error.
        """
        if name not in self.data:
            if default is None and required:
                self.fail(self.key(name), "is required")
            return default
        v = self.raw(name)
        ok = is_finite_number(v)
        if ok:
            ok = (v > lo if lo_open else v >= lo) and v <= hi
        if not ok:
            self.fail(
                self.key(name),
                f"must be a number in {_range(lo, hi, lo_open, unit)}, got {_show(v)}",
            )
        return float(v)

    def integer(self, name: str, default: int | None = None, *, choices: Collection[int]) -> int:
        """An integer from ``choices``."""
        if name not in self.data:
            if default is None:
                self.fail(self.key(name), "is required")
            return default  # type: ignore[return-value]
        v = self.raw(name)
        if isinstance(v, bool) or not isinstance(v, int) or v not in choices:
            allowed = ", ".join(str(c) for c in sorted(choices))
            self.fail(self.key(name), f"must be one of {allowed}, got {_show(v)}")
        return int(v)

    def vector(
        self,
        name: str,
        default: tuple[float, ...] | None = None,
        *,
        length: int | Collection[int] = 3,
        bound: float = math.inf,
        positive: bool = False,
        unit: str = "",
    ) -> tuple[float, ...] | None:
        """A list of finite numbers of the given length(s), each |v| <= bound (> 0 if positive)."""
        if name not in self.data:
            return default
        v = self.raw(name)
        lengths = (length,) if isinstance(length, int) else tuple(length)
        what = " or ".join(str(n) for n in lengths)
        u = f" {unit}" if unit else ""
        if not isinstance(v, list) or len(v) not in lengths:
            self.fail(self.key(name), f"must be a list of {what} numbers{u}, got {_show(v)}")
        for i, x in enumerate(v):
            good = is_finite_number(x)
            good = good and abs(x) <= bound and (x > 0 if positive else True)
            if not good:
                rng = f"(0, {bound:g}]" if positive else f"[-{bound:g}, {bound:g}]"
                self.fail(f"{self.key(name)}[{i}]", f"must be a number in {rng}{u}, got {_show(x)}")
        return tuple(float(x) for x in v)

    def tables(self, name: str) -> list[Table]:
        """An array of tables (``[[force]]``), each wrapped as ``name[i]``; [] when absent."""
        if name not in self.data:
            return []
        v = self.raw(name)
        if not isinstance(v, list):
            self.fail(self.key(name), f"must be an array of tables ([[{name}]]), got {_show(v)}")
        return [Table(item, f"{self.key(name)}[{i}]", self.path) for i, item in enumerate(v)]

    def table(self, name: str) -> Table | None:
        """A sub-table (``filter = {...}``), or None when absent."""
        if name not in self.data:
            return None
        return Table(self.raw(name), self.key(name), self.path)

    def finish(self, allowed: Collection[str]) -> None:
        """Raise InputError for the first key that was not read (a typo or an unsupported key).

        ``allowed`` lists the keys this table may hold, for the message.
        """
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            known = ", ".join(sorted(allowed))
            self.fail(self.key(unknown[0]), f"unknown key here; allowed: {known}")


def _range(lo: float, hi: float, lo_open: bool, unit: str) -> str:
    left = "(" if lo_open else "["
    lo_s = "-inf" if lo == -math.inf else f"{lo:g}"
    hi_s = "inf" if hi == math.inf else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}]" + (f" {unit}" if unit else "")
