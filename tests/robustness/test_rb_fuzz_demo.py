"""Fuzzing the demonstration readers (CSV, NPZ, MCAP) and the commands that read demos.

Each generated case is one mutation of a valid seed demo; ``read_demo`` must accept it or raise
a one-line ``InputError`` naming the file, and ``kinteach learn`` / ``kinteach refine`` on it must
exit 0 or 2 (one stderr line naming the file, no output file), never changing the input.
"""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

import numpy as np
import pytest
import rb_helpers as rb
from hypothesis import strategies as st

from kinteach.demo.readers import read_demo

CELLS = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e999",
    "",
    " ",
    "abc",
    "0x10",
    "1,2",
    "1e-400",
    "99999999999999999999999999",
    "--1",
    "1.0.0",
    "\x00",
    "１",
    "true",
]


@st.composite
def csv_case(draw: st.DrawFn, seed: bytes) -> tuple[str, bytes]:
    """A CSV-aware mutation: a bad cell, a bad header, reordered or missing rows, or bytes."""
    lines = seed.decode().splitlines()
    op = draw(st.sampled_from(["bad cell", "bad header", "row order", "ragged row", "bytes"]))
    if op == "bad cell":
        r = draw(st.integers(2, len(lines) - 1))
        cells = lines[r].split(",")
        c = draw(st.integers(0, len(cells) - 1))
        cell = draw(st.sampled_from(CELLS))
        kind = "nan/inf" if cell.lower().lstrip("-") in ("nan", "inf", "1e999") else "bad cell"
        cells[c] = cell
        lines[r] = ",".join(cells)
        return kind, ("\n".join(lines) + "\n").encode("utf-8", "surrogatepass")
    if op == "bad header":
        header = draw(
            st.sampled_from(
                [
                    "x,y,z",
                    "t,x,x,z",
                    "t,,y,z",
                    "T,x,y,z",
                    "t;x;y;z",
                    "t,x,y,z,extra",
                    "t,interaction,y,z",
                    "t",
                ]
            )
        )
        lines[1] = header
        return "bad header", ("\n".join(lines) + "\n").encode()
    if op == "row order":
        i, j = draw(st.integers(2, len(lines) - 1)), draw(st.integers(2, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
        return "rows swapped (t order)", ("\n".join(lines) + "\n").encode()
    if op == "ragged row":
        r = draw(st.integers(2, len(lines) - 1))
        lines[r] += draw(st.sampled_from([",1", ",", ""]))
        lines[r] = lines[r] if lines[r].count(",") != 3 else lines[r].rsplit(",", 1)[0]
        return "ragged row", ("\n".join(lines) + "\n").encode()
    return draw(rb.byte_mutation(seed))


def _npz_bytes(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


NPZ_VARIANTS = {
    "missing key": lambda t, X: {"t": t, "data": X},
    "wrong type": lambda t, X: {
        "t": t.astype(str),
        "data": X,
        "columns": np.array(["x", "y", "z"]),
    },
    "wrong shape": lambda t, X: {"t": t, "data": X.T, "columns": np.array(["x", "y", "z"])},
    "nan/inf": lambda t, X: {
        "t": t,
        "data": np.where(X > 0.45, np.nan, X),
        "columns": np.array(["x", "y", "z"]),
    },
    "huge number": lambda t, X: {"t": t * 1e308, "data": X, "columns": np.array(["x", "y", "z"])},
    "object array (pickle)": lambda t, X: {
        "t": t,
        "data": X,
        "columns": np.array(["x", 1, None], dtype=object),
    },
    "extra key": lambda t, X: {
        "t": t,
        "data": X,
        "columns": np.array(["x", "y", "z"]),
        "mask": np.array(["yes"] * t.size),
    },
    "duplicate column": lambda t, X: {"t": t, "data": X, "columns": np.array(["x", "x", "z"])},
    "no data columns": lambda t, X: {"t": t, "data": X[:, :0], "columns": np.array([], dtype=str)},
    "column named t": lambda t, X: {"t": t, "data": X, "columns": np.array(["t", "y", "z"])},
    "2-D t": lambda t, X: {"t": t[:, None], "data": X, "columns": np.array(["x", "y", "z"])},
}


@st.composite
def npz_case(draw: st.DrawFn, seed: bytes) -> tuple[str, bytes]:
    if draw(st.booleans()):
        import seed_files

        t, X = seed_files.demo_arrays()
        kind = draw(st.sampled_from(sorted(NPZ_VARIANTS)))
        return kind, _npz_bytes(**NPZ_VARIANTS[kind](t, X))
    return draw(rb.byte_mutation(seed))


def _case_strategy(seeds: dict[str, Path]) -> st.SearchStrategy:
    fmt = st.sampled_from(["csv", "npz", "mcap"])

    def pick(f: str) -> st.SearchStrategy:
        raw = seeds[f].read_bytes()
        inner = {"csv": csv_case, "npz": npz_case}.get(f)
        strat = inner(raw) if inner else rb.byte_mutation(raw)
        return strat.map(lambda kb: (f, *kb))

    return fmt.flatmap(pick)


def _run_case(seeds: dict[str, Path], case: tuple[str, str, bytes]) -> None:
    fmt, kind, data = case
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        src = root / f"fuzzed.{fmt}"
        src.write_bytes(data)
        out = root / "out"
        out.mkdir()
        rb.check_library(f"demo {fmt.upper()}", kind, read_demo, src)
        rb.check_cli(
            f"demo {fmt.upper()} (learn)",
            kind,
            ["learn", str(src), "--states", "2", "-o", str(out / "p.json")],
            [src],
            out,
        )
        rb.check_cli(
            f"demo {fmt.upper()} (refine)",
            kind,
            [
                "refine",
                str(seeds["primitive"]),
                str(src),
                "--eta",
                "0.5",
                "-o",
                str(out / "r.json"),
            ],
            [src, seeds["primitive"]],
            out,
        )


@pytest.fixture(scope="module")
def demo_strategy(seeds):
    return _case_strategy(seeds)


def test_fuzz_demo_readers(seeds) -> None:
    """Every mutated CSV/NPZ/MCAP demo is read or refused with one line naming the file, and
    learn/refine on it exit 0 or 2 with no output left on refusal."""
    from hypothesis import given, settings

    @settings(max_examples=rb.N_CI * 3, **rb.SETTINGS)
    @given(case=_case_strategy(seeds))
    def inner(case):
        _run_case(seeds, case)

    inner()


@pytest.mark.fuzz_full
def test_fuzz_demo_readers_full(seeds) -> None:
    """The long run of ``test_fuzz_demo_readers`` (thousands of cases)."""
    from hypothesis import given, settings

    @settings(max_examples=rb.N_FULL * 3, **rb.SETTINGS)
    @given(case=_case_strategy(seeds))
    def inner(case):
        _run_case(seeds, case)

    inner()


def _special_paths(root: Path, seeds: dict[str, Path]) -> list[tuple[str, Path]]:
    folder = root / "folder.csv"
    folder.mkdir()
    dangling = root / "dangling.csv"
    dangling.symlink_to(root / "nowhere.csv")
    to_folder = root / "to_folder.npz"
    to_folder.symlink_to(folder, target_is_directory=True)
    link = root / "link.csv"
    link.symlink_to(seeds["csv"])
    loop = root / "loop.csv"
    loop.symlink_to(loop)
    return [
        ("folder instead of file", folder),
        ("dangling symlink", dangling),
        ("symlink to a folder", to_folder),
        ("symlink to a valid file", link),
        ("symlink loop", loop),
        ("missing file", root / "missing.mcap"),
        ("no suffix", root / "demo"),
        ("unknown suffix", root / "demo.xlsx"),
    ]


@pytest.mark.parametrize("via", ["library", "CliRunner", "subprocess"])
def test_demo_special_paths(seeds, tmp_path: Path, via: str) -> None:
    """Folders, symlinks (dangling, looping, to folders), missing files and unknown suffixes:
    read through a symlink to a valid file, refused with one line naming the path otherwise."""
    out = tmp_path / "out"
    out.mkdir()
    for kind, p in _special_paths(tmp_path, seeds):
        if via == "library":
            res = rb.check_library("demo paths", kind, read_demo, p, watch=[seeds["csv"]])
            assert (res == rb.ACCEPTED) == (kind == "symlink to a valid file"), kind
        else:
            code, _ = rb.check_cli(
                "demo paths (learn)",
                kind,
                ["learn", str(p), "--states", "2", "-o", str(out / "p.json")],
                [p],
                out,
                subprocess_run=via == "subprocess",
            )
            assert (code == 0) == (kind == "symlink to a valid file"), kind
            (out / "p.json").unlink(missing_ok=True)


SUBPROCESS_CASES = [
    ("nan/inf", b"t,x\n0,1\n0.1,nan\n0.2,3\n"),
    ("binary junk", b"\x89PNG\r\n\x1a\n\x00\x00garbage"),
    ("utf-16 encoding", "t,x\n0,1\n0.1,2\n".encode("utf-16")),
    ("empty file", b""),
]


@pytest.mark.parametrize(("kind", "data"), SUBPROCESS_CASES, ids=[k for k, _ in SUBPROCESS_CASES])
def test_demo_subprocess_sample(tmp_path: Path, kind: str, data: bytes) -> None:
    """A sample of bad demos through a real ``python -m kinteach learn`` process: exit 2, one
    stderr line naming the file, no traceback, no output."""
    src = tmp_path / "bad.csv"
    src.write_bytes(data)
    out = tmp_path / "out"
    out.mkdir()
    code, _ = rb.check_cli(
        "demo CSV (learn)",
        kind,
        ["learn", str(src), "-o", str(out / "p.json")],
        [src],
        out,
        subprocess_run=True,
    )
    assert code == 2
