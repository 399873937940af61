"""Shared machinery of the robustness tests: mutators, the contract checks, the result table.

Every reader is fed a valid seed file changed by one *mutation* (drawn by hypothesis). The
contract (docs/design.md 3.1) is checked for each case:

- library level: the reader returns normally (the mutation left a valid file) or raises
  ``InputError`` whose message is one line and names the file; anything else fails the test;
- CLI level: exit code 0 or 2; on 2 exactly one line on stderr, naming the file, no traceback,
  and no output file (nor temporary file) left in the output folder;
- the input file's bytes are the same before and after.

``record`` collects (area, reader, case kind, outcome) counts; ``conftest.py`` writes them to
``docs/robustness.md`` at the end of a session when ``KINTEACH_WRITE_ROBUSTNESS_DOC=1``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from kinteach.errors import InputError

# Case budgets: the default suite (CI) and the long run (``-m fuzz_full``).
N_CI = 40
N_FULL = 600
SETTINGS = {
    "derandomize": True,
    "deadline": None,
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much],
}

# (area, reader, kind, outcome) -> count, filled by ``record``.
RESULTS: Counter[tuple[str, str, str, str]] = Counter()
ACCEPTED = "accepted (still valid)"
REJECTED = "InputError, one line naming the file"
CLI_OK = "exit 0"
CLI_REJECTED = "exit 2, one stderr line naming the file, no output"


def record(area: str, reader: str, kind: str, outcome: str, n: int = 1) -> None:
    """Count one (or ``n``) tried case(s) for the generated table."""
    RESULTS[(area, reader, kind, outcome)] += n


def ci_and_full(strategy: st.SearchStrategy, n_ci: int = N_CI, n_full: int = N_FULL):
    """Decorator: turn ``body(case)`` into two tests, the CI one and a ``fuzz_full`` one.

    Usage: ``test_x, test_x_full = ci_and_full(strategy)(body)``.
    """
    import pytest
    from hypothesis import given

    def deco(body: Callable[[Any], None]):
        ci = settings(max_examples=n_ci, **SETTINGS)(given(strategy)(body))
        full = settings(max_examples=n_full, **SETTINGS)(given(strategy)(body))
        full = pytest.mark.fuzz_full(full)
        return ci, full

    return deco


def sha(path: Path) -> str:
    """SHA-256 of a file's bytes (a folder: of its listing and files)."""
    if path.is_dir():
        h = hashlib.sha256()
        for p in sorted(path.rglob("*")):
            h.update(str(p.relative_to(path)).encode())
            if p.is_file():
                h.update(p.read_bytes())
        return h.hexdigest()
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.exists() else "-"


# ---- byte-level mutations --------------------------------------------------------------------
JUNK = [
    b"\x00",
    b"\xff\xfe",
    b"\x89PNG\r\n\x1a\n",
    b"\xc3\x28",
    b"\r",
    b"\n\n",
    b",",
    b'"',
    b"[",
    b"]",
    b"{",
    b"=",
    b"#",
    b"nan",
    b"1e999",
    b"-",
    b"\t",
    "é".encode(),
    b"\x1b[31m",
]


@st.composite
def byte_mutation(draw: st.DrawFn, seed: bytes) -> tuple[str, bytes]:
    """One byte-level change of ``seed``: (kind, new bytes)."""
    kind = draw(
        st.sampled_from(
            [
                "truncate",
                "byte flip",
                "insert junk",
                "delete span",
                "empty file",
                "binary junk",
                "utf-16 encoding",
                "latin-1 bytes",
                "duplicate span",
            ]
        )
    )
    n = len(seed)
    if kind == "truncate":
        return kind, seed[: draw(st.integers(0, max(n - 1, 0)))]
    if kind == "byte flip":
        i = draw(st.integers(0, n - 1))
        bit = draw(st.integers(0, 7))
        return kind, seed[:i] + bytes([seed[i] ^ (1 << bit)]) + seed[i + 1 :]
    if kind == "insert junk":
        i = draw(st.integers(0, n))
        return kind, seed[:i] + draw(st.sampled_from(JUNK)) + seed[i:]
    if kind == "delete span":
        i = draw(st.integers(0, n - 1))
        j = draw(st.integers(i + 1, min(n, i + 64)))
        return kind, seed[:i] + seed[j:]
    if kind == "duplicate span":
        i = draw(st.integers(0, n - 1))
        j = draw(st.integers(i + 1, min(n, i + 64)))
        return kind, seed[:j] + seed[i:j] + seed[j:]
    if kind == "empty file":
        return kind, b""
    if kind == "binary junk":
        return kind, draw(st.binary(min_size=1, max_size=256))
    if kind == "utf-16 encoding":
        return kind, seed.decode("utf-8", "replace").encode("utf-16")
    # latin-1: a non-ASCII character written as one latin-1 byte (invalid UTF-8)
    i = draw(st.integers(0, n))
    return kind, seed[:i] + "µ°".encode("latin-1") + seed[i:]


# ---- structural mutations of JSON/TOML-like documents ----------------------------------------
HUGE_INT = 10**400
BAD_VALUES: list[tuple[str, Any]] = [
    ("wrong type", "text"),
    ("wrong type", True),
    ("wrong type", []),
    ("wrong type", {}),
    ("wrong type", [["nested"]]),
    ("wrong type", {"a": 1}),
    ("nan/inf", float("nan")),
    ("nan/inf", float("inf")),
    ("nan/inf", -float("inf")),
    ("huge number", 1e308),
    ("huge number", -1e308),
    ("huge number", HUGE_INT),
    ("huge number", 1e-320),
    ("wrong type", 0),
    ("wrong type", -1),
    ("wrong type", [1.0, "x", None]),
]


def paths_of(doc: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path (tuples of dict keys / list indices) in a nested document."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths_of(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:4]):  # the first few elements are enough
            out += paths_of(v, (*prefix, i))
    return out


def _get_parent(doc: Any, path: tuple) -> tuple[Any, Any]:
    node = doc
    for k in path[:-1]:
        node = node[k]
    return node, path[-1]


@st.composite
def structural_mutation(draw: st.DrawFn, doc: Any) -> tuple[str, Any]:
    """One change of a parsed document: a key removed or added, or a value replaced."""
    new = json.loads(json.dumps(doc))  # deep copy
    paths = paths_of(new)
    path = draw(st.sampled_from(paths))
    parent, key = _get_parent(new, path)
    op = draw(st.sampled_from(["missing key", "extra key", "replace value"]))
    if op == "missing key" and isinstance(parent, dict):
        del parent[key]
        return "missing key", new
    if op == "extra key" and isinstance(parent, dict):
        parent[draw(st.sampled_from(["extra", "Frame", "stifness", "x y", ""]))] = 1
        return "extra key", new
    kind, value = draw(st.sampled_from(BAD_VALUES))
    parent[key] = value
    return kind, new


# ---- the contract checks ---------------------------------------------------------------------
def names_file(message: str, path: Path) -> bool:
    """True if ``message`` names ``path`` (its full text or its file name)."""
    return str(path) in message or path.name in message


def known_bug(e: BaseException) -> str | None:
    """The xfail test that covers ``e`` when it is a known bug in a file owned elsewhere."""
    import traceback

    where = [f.filename for f in traceback.extract_tb(e.__traceback__)]
    for (etype, module), test in KNOWN_BUGS.items():
        if isinstance(e, etype) and any(module in w for w in where):
            return test
    return None


# (exception type, module path fragment) -> the strict xfail test documenting it
KNOWN_BUGS: dict[tuple[type, str], str] = {
    (UnicodeDecodeError, "kinteach/robot/config.py"): "test_robot_toml_not_utf8",
    (RecursionError, "tomllib"): "test_robot_toml_deeply_nested",
    (OverflowError, "kinteach/robot/config.py"): "test_robot_toml_huge_integer",
    (TypeError, "kinteach/robot/config.py"): "test_robot_toml_huge_integer",
    (ValueError, "kinteach/robot/pinocchio_model.py"): "test_urdf_pinocchio_refuses",
    (RuntimeError, "kinteach/robot/"): "test_urdf_pinocchio_refuses",
}


def check_library(
    area: str,
    kind: str,
    fn: Callable[[Path], Any],
    path: Path,
    watch: Sequence[Path] = (),
    *,
    tolerate_known: bool = False,
) -> str:
    """Call ``fn(path)``; return ACCEPTED or REJECTED, failing on any other outcome.

    ``watch``: further input files whose bytes must not change (default: ``path``).
    ``tolerate_known``: a known bug (``KNOWN_BUGS``, each with its strict xfail test) is
    recorded as such instead of failing, so the fuzzing goes on past it."""
    files = list(watch) or [path]
    before = [sha(p) for p in files]
    try:
        fn(path)
        outcome = ACCEPTED
    except InputError as e:
        msg = str(e)
        assert "\n" not in msg and "\r" not in msg, f"{kind}: message is not one line: {msg!r}"
        assert e.path is not None or names_file(msg, path), (  # noqa: PT017 - classifies an outcome
            f"{kind}: names no file: {msg!r}"
        )
        outcome = REJECTED
    except Exception as e:
        test = known_bug(e) if tolerate_known else None
        if test is None:
            raise
        outcome = f"KNOWN BUG {type(e).__name__} (xfail {test})"
    assert [sha(p) for p in files] == before, f"{kind}: the input was modified"
    record("library", area, kind, outcome)
    return outcome


ERROR_LINE = re.compile(r"^kinteach: error: .+$")


def check_cli(
    area: str,
    kind: str,
    args: Sequence[str],
    inputs: Sequence[Path],
    outdir: Path,
    *,
    subprocess_run: bool = False,
    env: dict[str, str] | None = None,
    timeout: float = 120,
    allowed: tuple[int, ...] = (0, 2),
    tolerate_known: bool = False,
    names: Sequence[Path] = (),
) -> tuple[int, str]:
    """Run the CLI; check the exit code is ``allowed`` and, on 2, one line naming an input and
    no new files (3, a diverged simulation, is allowed for ``run``: also one line).

    Returns (exit code, stderr)."""
    before = [sha(p) for p in inputs]
    listing = sorted(p.name for p in outdir.iterdir())
    if subprocess_run:
        import subprocess
        import sys

        proc = subprocess.run(
            [sys.executable, "-m", "kinteach", *args],
            capture_output=True,
            text=True,
            timeout=timeout,
            env={**os.environ, "CI": "1", **(env or {})},
        )
        code, err = proc.returncode, proc.stderr
    else:
        from click.testing import CliRunner

        from kinteach.cli.main import cli

        res = CliRunner().invoke(cli, list(args))
        code, err = res.exit_code, res.stderr
        if res.exception is not None and not isinstance(res.exception, SystemExit):
            test = known_bug(res.exception) if tolerate_known else None
            if test is not None:
                via = "CliRunner"
                bug = f"KNOWN BUG {type(res.exception).__name__} (xfail {test})"
                record(f"CLI ({via})", area, kind, bug)
                return -1, res.stderr
            raise AssertionError(f"{kind}: {args} raised {res.exception!r}") from res.exception
    assert "Traceback" not in err, f"{kind}: traceback on stderr:\n{err}"
    assert code in allowed, f"{kind}: {args} exited {code}; stderr:\n{err}"
    assert [sha(p) for p in inputs] == before, f"{kind}: an input was modified"
    if code == 3:
        assert len(err.strip("\n").split("\n")) == 1, f"{kind}: exit 3, not one line:\n{err}"
    if code == 2:
        lines = err.strip("\n").split("\n")
        assert len(lines) == 1, f"{kind}: {len(lines)} stderr lines:\n{err}"
        assert ERROR_LINE.match(lines[0]), f"{kind}: not a kinteach error line: {lines[0]!r}"
        named = [*inputs, *names]
        assert any(p.name in lines[0] for p in named), f"{kind}: names no file: {lines[0]!r}"
        after = sorted(p.name for p in outdir.iterdir())
        assert after == listing, f"{kind}: files left behind: {set(after) - set(listing)}"
    via = "subprocess" if subprocess_run else "CliRunner"
    outcome = {2: CLI_REJECTED, 0: CLI_OK}.get(code, f"exit {code} (one line)")
    if code == 3:
        outcome = "exit 3 (simulation diverged; valid but unstable config), one line"
    record(f"CLI ({via})", area, kind, outcome)
    return code, err


def write_markdown(path: Path) -> None:
    """The table of what was tried (``RESULTS``) as markdown."""
    rows = sorted(RESULTS.items())
    lines = [
        "# Robustness: what was tried and what each case gives",
        "",
        "Generated by the test run itself (`KINTEACH_WRITE_ROBUSTNESS_DOC=1 pytest",
        "tests/robustness`, see `tests/robustness/rb_helpers.py`); do not edit by hand. Each row",
        "counts the generated cases of one kind fed to one reader (hypothesis, derandomized, so",
        "the counts are reproducible) and the outcome the contract allows (design 3.1): the",
        "reader accepts a mutation that left a valid file, or rejects it with one `InputError`",
        "line naming the file; through the CLI, exit 0 or exit 2 with one stderr line naming the",
        "file and no output left (exit 3, one line, for a robot whose valid but unstable config",
        "makes the simulation diverge). No case gave a traceback, another exit code, or a",
        "modified input (the run fails if one does), except the rows marked KNOWN BUG: those",
        "are bugs in files owned elsewhere, each pinned by a strict xfail test listed at the end.",
        "Faults, determinism, limits and safety checks are recorded as rows too.",
        "",
        "| level | reader / area | case | outcome | cases |",
        "| --- | --- | --- | --- | ---: |",
    ]
    lines += [f"| {a} | {r} | {k} | {o} | {n} |" for (a, r, k, o), n in rows]
    lines += ["", f"Total: {sum(RESULTS.values())} cases.", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


def position_run(primitive: object, duration: str, out: object) -> list[str]:
    """``kinteach run`` arguments: the LWR under position control for ``duration`` s into
    ``out`` (the robustness tests' plain run)."""
    return ["run", "--robot", "lwr4", "--primitive", str(primitive), "--controller", "position",
            "--duration", str(duration), "-o", str(out)]  # fmt: skip
