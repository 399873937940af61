"""``--fail-if`` gates: a tiny, safe expression language over a run summary (no ``eval``).

Grammar (whitespace-separated tokens are not required)::

    expr  := term ("or" term)*
    term  := cmp ("and" cmp)*
    cmp   := PATH OP NUMBER | "(" expr ")"
    PATH  := name ("." name | "[" int "]")*      e.g. frames.ee.error_max_m, interaction[0].stop
    OP    := < | <= | > | >= | == | !=

A gate *fails* (the run exits 4) when its expression is **true**: ``--fail-if
'frames.ee.error_max_m > 0.003'`` fails a run whose end-effector error exceeded 3 mm. A path that
does not exist in the summary, or that names a non-number, is an InputError (exit 2) that lists
the keys available at that level.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from kinteach.errors import GateError, InputError

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    ">": operator.gt,
}
_TOKEN = re.compile(
    r"\s*(?:(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)(?![\w.])"
    r"|(?P<op><=|>=|==|!=|<|>)"
    r"|(?P<paren>[()])"
    r"|(?P<word>[A-Za-z_][\w-]*(?:(?:\.[A-Za-z_][\w-]*)|(?:\.\d+)|(?:\[\d+\]))*))"
)


@dataclass(frozen=True, slots=True)
class Comparison:
    """One ``path op number`` term."""

    path: tuple[str | int, ...]
    op: str
    value: float

    def text(self) -> str:
        """The term as written (canonical form)."""
        parts = []
        for p in self.path:
            parts.append(f"[{p}]" if isinstance(p, int) else ("." + p if parts else p))
        return f"{''.join(parts)} {self.op} {self.value:g}"


@dataclass(frozen=True, slots=True)
class Gate:
    """A parsed gate: ``terms`` is an or-list of and-lists of Comparisons or nested Gates."""

    source: str
    terms: tuple[tuple[Comparison | Gate, ...], ...]

    def evaluate(self, summary: Mapping) -> bool:
        """True when the expression holds (i.e. the gate fails the run)."""
        return any(all(_eval(c, summary) for c in conj) for conj in self.terms)


def _eval(node: Comparison | Gate, summary: Mapping) -> bool:
    if isinstance(node, Gate):
        return node.evaluate(summary)
    return _OPS[node.op](lookup(summary, node.path), node.value)


def lookup(summary: Mapping, path: tuple[str | int, ...]) -> float:
    """The number at ``path`` in ``summary``; InputError naming what is available otherwise."""
    cur: object = summary
    seen: list[str] = []
    for key in path:
        if isinstance(key, int):
            if not isinstance(cur, list | tuple) or key >= len(cur):
                n = len(cur) if isinstance(cur, list | tuple) else 0
                raise InputError(
                    f"--fail-if: {'.'.join(seen) or '<summary>'} has no item [{key}] ({n} items)"
                )
            cur = cur[key]
            seen.append(f"[{key}]")
            continue
        if not isinstance(cur, Mapping) or key not in cur:
            avail = ", ".join(sorted(map(str, cur))) if isinstance(cur, Mapping) else "none"
            where = ".".join(seen) or "the summary"
            raise InputError(f"--fail-if: no key {key!r} in {where}; available: {avail}")
        cur = cur[key]
        seen.append(key)
    if isinstance(cur, bool):
        return float(cur)
    if not isinstance(cur, int | float) or (isinstance(cur, float) and math.isnan(cur)):
        raise InputError(f"--fail-if: {'.'.join(map(str, path))} is not a number ({cur!r})")
    return float(cur)


def _tokenize(text: str) -> list[tuple[str, str]]:
    tokens: list[tuple[str, str]] = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise InputError(f"--fail-if {text!r}: cannot read from {text[pos:].strip()!r}")
        kind = m.lastgroup
        assert kind is not None
        tokens.append((kind, m.group(kind)))
        pos = m.end()
    return tokens


def _parse_path(word: str) -> tuple[str | int, ...]:
    out: list[str | int] = []
    for piece in re.findall(r"\[(\d+)\]|([^.\[\]]+)", word):
        idx, name = piece
        if idx:
            out.append(int(idx))
        elif name.isdigit():
            out.append(int(name))
        else:
            out.append(name)
    return tuple(out)


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = _tokenize(text)
        self.i = 0

    def error(self, what: str) -> InputError:
        return InputError(f"--fail-if {self.text!r}: {what}")

    def peek(self) -> tuple[str, str] | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take(self) -> tuple[str, str]:
        tok = self.peek()
        if tok is None:
            raise self.error("unexpected end of expression")
        self.i += 1
        return tok

    def expr(self) -> Gate:
        terms = [self.term()]
        while self.peek() == ("word", "or"):
            self.i += 1
            terms.append(self.term())
        return Gate(self.text, tuple(terms))

    def term(self) -> tuple[Comparison | Gate, ...]:
        cmps = [self.cmp()]
        while self.peek() == ("word", "and"):
            self.i += 1
            cmps.append(self.cmp())
        return tuple(cmps)

    def cmp(self) -> Comparison | Gate:
        kind, val = self.take()
        if (kind, val) == ("paren", "("):
            inner = self.expr()
            if self.take() != ("paren", ")"):
                raise self.error("expected ')'")
            return inner
        if kind != "word" or val in ("and", "or"):
            raise self.error(f"expected a summary path, got {val!r}")
        okind, op = self.take()
        if okind != "op":
            raise self.error(f"expected one of {' '.join(_OPS)} after {val!r}, got {op!r}")
        nkind, num = self.take()
        if nkind != "num":
            raise self.error(f"expected a number after {op!r}, got {num!r}")
        return Comparison(_parse_path(val), op, float(num))


def parse_gate(text: str) -> Gate:
    """Parse one ``--fail-if`` expression; InputError (exit 2) on a syntax error."""
    if not text.strip():
        raise InputError("--fail-if: empty expression")
    p = _Parser(text)
    gate = p.expr()
    if p.peek() is not None:
        raise p.error(f"unexpected {p.peek()[1]!r}")  # type: ignore[index]
    return gate


def check_gates(gates: list[Gate] | tuple[Gate, ...], summary: Mapping) -> None:
    """Raise GateError (exit 4) naming every gate whose expression holds on ``summary``."""
    failed = [g.source for g in gates if g.evaluate(summary)]
    if failed:
        raise GateError("gate failed: " + "; ".join(failed))
