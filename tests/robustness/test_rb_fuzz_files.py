"""Fuzzing the other readers: primitive JSON, teach scripts, scenes, robot.toml, URDF, marker CSV
and marker mappings, each at library level and through the CLI.

Library: every mutation is read or refused with a one-line ``InputError`` naming the file.
CLI: ``show``/``generate`` for every primitive case; ``run`` (teach script, scene, robot) and
``retarget`` (markers, mapping) for a sample, since each valid case runs a short simulation.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable
from functools import cache
from pathlib import Path

import pytest
import rb_helpers as rb
import toml_dump
from hypothesis import given, settings
from hypothesis import strategies as st

from kinteach._toml import tomllib
from kinteach.primitive import load_primitive
from kinteach.primitive.io import content_hash
from kinteach.retarget.markers import MARKER_SET, read_markers
from kinteach.sim.scene import load_scene
from kinteach.teach import load_teach_script


@cache
def _robot(name: str):
    from kinteach.robot import load_robot

    return load_robot(name)


def _lwr_frames() -> set[str]:
    r = _robot("lwr4")
    return set(r.frames) | set(r.links)


# ---- mutation strategies per format ----------------------------------------------------------
def json_case(seed: bytes) -> st.SearchStrategy:
    """Bytes, a structural change left with a stale hash, or one re-hashed (reaches validation)."""
    doc = json.loads(seed)

    def structural(rehash: bool) -> st.SearchStrategy:
        def enc(kd):
            kind, new = kd
            if rehash and isinstance(new, dict):
                with contextlib.suppress(ValueError):  # NaN/inf cannot be hashed: write it anyway
                    new["content_sha256"] = content_hash(new)
                kind += " (re-hashed)"
            return kind, json.dumps(new, indent=1).encode()  # NaN/inf as JSON literals

        return rb.structural_mutation(doc).map(enc)

    return st.one_of(rb.byte_mutation(seed), structural(False), structural(True), structural(True))


def toml_case(seed: bytes) -> st.SearchStrategy:
    doc = tomllib.loads(seed.decode())
    structural = rb.structural_mutation(doc).map(
        lambda kd: (kd[0], toml_dump.dumps(kd[1]).encode())
    )
    return st.one_of(rb.byte_mutation(seed), structural, structural)


XML_VALUES = [
    "nan",
    "inf",
    "-1",
    "0",
    "1e999",
    "abc",
    "",
    "1 2",
    "../../etc/passwd.stl",
    "/etc/hostname.stl",
    "package://x/../../outside.stl",
]


@st.composite
def urdf_case(draw: st.DrawFn, seed: bytes) -> tuple[str, bytes]:
    if draw(st.booleans()):
        return draw(rb.byte_mutation(seed))
    root = ET.fromstring(seed)
    elements = list(root.iter())
    el = draw(st.sampled_from(elements))
    op = draw(
        st.sampled_from(
            ["attribute value", "missing attribute", "missing element", "duplicate element"]
        )
    )
    if op in ("attribute value", "missing attribute") and el.attrib:
        attr = draw(st.sampled_from(sorted(el.attrib)))
        if op == "missing attribute":
            del el.attrib[attr]
            kind = "missing key"
        else:
            el.set(attr, draw(st.sampled_from(XML_VALUES)))
            kind = "wrong value"
    else:
        parent = next((p for p in root.iter() if el in list(p)), None)
        if parent is None:
            return "empty file", b""
        if op == "missing element":
            parent.remove(el)
            kind = "missing key"
        else:
            parent.append(ET.fromstring(ET.tostring(el)))
            kind = "extra key"
    return kind, ET.tostring(root)


MARKER_CELLS = ["nan", "", "1e999", "abc", "5000.0", "-inf", '"1,2"']


@st.composite
def marker_case(draw: st.DrawFn, seed: bytes) -> tuple[str, bytes]:
    if draw(st.booleans()):
        return draw(rb.byte_mutation(seed))
    lines = seed.decode().splitlines()
    op = draw(st.sampled_from(["cell", "drop column", "t order", "gap"]))
    if op == "cell":
        r = draw(st.integers(1, len(lines) - 1))
        cells = lines[r].split(",")
        cells[draw(st.integers(0, len(cells) - 1))] = draw(st.sampled_from(MARKER_CELLS))
        lines[r] = ",".join(cells)
        kind = "bad cell"
    elif op == "drop column":
        c = draw(st.integers(0, lines[0].count(",")))
        lines = [",".join(x for i, x in enumerate(ln.split(",")) if i != c) for ln in lines]
        kind = "missing key"
    elif op == "t order":
        lines[1], lines[2] = lines[2], lines[1]
        kind = "rows swapped (t order)"
    else:
        cells = lines[-1].split(",")
        cells[0] = "99.0"
        lines[-1] = ",".join(cells)
        kind = "time gap"
    return kind, ("\n".join(lines) + "\n").encode()


# ---- readers: (seed key, file name, strategy, library call) ----------------------------------
def _robot_from(folder: Path):
    from kinteach.robot import load_robot

    return load_robot(str(folder / "robot.urdf"))


def _mapping(p: Path):
    from kinteach.retarget.mapping import load_mapping

    return load_mapping(p, _robot("justin19"))


READERS: dict[str, tuple[str, str, Callable[[bytes], st.SearchStrategy], Callable]] = {
    "primitive JSON": ("primitive", "p.json", json_case, load_primitive),
    "teach script (guide)": (
        "teach",
        "s.toml",
        toml_case,
        lambda p: load_teach_script(p, _lwr_frames()),
    ),
    "teach script (force)": (
        "teach_force",
        "s.toml",
        toml_case,
        lambda p: load_teach_script(p, _lwr_frames()),
    ),
    "scene": ("scene", "scene.toml", toml_case, load_scene),
    "robot.toml": ("robot_dir", "robot.toml", toml_case, None),
    "URDF": ("robot_dir", "robot.urdf", urdf_case, None),
    "marker CSV": (
        "markers",
        "markers.csv",
        marker_case,
        lambda p: read_markers(p, required=MARKER_SET),
    ),
    "marker mapping": ("mapping", "map.toml", toml_case, _mapping),
}


def _seed_bytes(seeds: dict[str, Path], reader: str) -> bytes:
    key, name, _, _ = READERS[reader]
    src = seeds[key] / name if seeds[key].is_dir() else seeds[key]
    return src.read_bytes()


def _materialize(seeds: dict[str, Path], reader: str, data: bytes, root: Path) -> Path:
    """Write the case; robot files go into a copy of the robot folder."""
    key, name, _, _ = READERS[reader]
    if seeds[key].is_dir():
        folder = root / "robot"
        shutil.copytree(seeds[key], folder)
        (folder / name).write_bytes(data)
        return folder / name
    p = root / name
    p.write_bytes(data)
    return p


def _library(seeds: dict[str, Path], reader: str, case: tuple[str, bytes]) -> None:
    kind, data = case
    fn = READERS[reader][3]
    with tempfile.TemporaryDirectory() as d:
        p = _materialize(seeds, reader, data, Path(d))
        call = fn if fn is not None else (lambda q: _robot_from(q.parent))
        rb.check_library(reader, kind, call, p, watch=[p], tolerate_known=fn is None)


def _cli_args(seeds: dict[str, Path], reader: str, p: Path, out: Path) -> list[str]:
    run = [
        "run",
        "--primitive",
        str(seeds["primitive"]),
        "--controller",
        "position",
        "--duration",
        "0.02",
        "-o",
        str(out / "run.mcap"),
    ]
    if reader.startswith("teach"):
        return [*run, "--robot", "lwr4", "--teach-script", str(p)]
    if reader == "scene":
        return [*run, "--robot", "lwr4", "--scene", str(p)]
    if reader in ("robot.toml", "URDF"):
        return [*run, "--robot", str(p.parent / "robot.urdf")]
    if reader == "marker CSV":
        return ["retarget", str(p), "-o", str(out / "demo.csv")]
    if reader == "marker mapping":
        return ["retarget", str(seeds["markers"]), "--mapping", str(p), "-o", str(out / "d.csv")]
    raise AssertionError(reader)


def _cli(seeds: dict[str, Path], reader: str, case: tuple[str, bytes], subprocess_run=False) -> int:
    kind, data = case
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        p = _materialize(seeds, reader, data, root)
        out = root / "out"
        out.mkdir()
        if reader == "primitive JSON":
            rb.check_cli(reader + " (show)", kind, ["show", str(p), "--json"], [p], out)
            code, _ = rb.check_cli(
                reader + " (generate)",
                kind,
                ["generate", str(p), "-o", str(out / "g.csv")],
                [p],
                out,
                subprocess_run=subprocess_run,
            )
            return code
        inputs = [p, seeds["primitive"]] if reader != "marker CSV" else [p]
        robot = reader in ("robot.toml", "URDF")
        sim = reader == "marker mapping"  # marker control is a simulation: it may diverge (3)
        code, _ = rb.check_cli(
            reader + f" ({_cli_args(seeds, reader, p, out)[0]})",
            kind,
            _cli_args(seeds, reader, p, out),
            inputs,
            out,
            subprocess_run=subprocess_run,
            tolerate_known=robot,
            allowed=(0, 2, 3) if robot or sim else (0, 2),
        )
        return code


# ---- the tests -------------------------------------------------------------------------------
def _fuzz(seeds, reader: str, n: int, body) -> None:
    strategy = READERS[reader][2](_seed_bytes(seeds, reader))

    @settings(max_examples=n, **rb.SETTINGS)
    @given(case=strategy)
    def inner(case):
        body(seeds, reader, case)

    inner()


@pytest.mark.parametrize("reader", sorted(READERS))
def test_fuzz_reader_library(seeds, reader: str) -> None:
    """Every mutation is read, or refused with one InputError line naming the file; the input
    is never modified."""
    _fuzz(seeds, reader, rb.N_CI, _library)


@pytest.mark.fuzz_full
@pytest.mark.parametrize("reader", sorted(READERS))
def test_fuzz_reader_library_full(seeds, reader: str) -> None:
    """The long run of ``test_fuzz_reader_library``."""
    _fuzz(seeds, reader, rb.N_FULL, _library)


CLI_SAMPLE = {"primitive JSON": rb.N_CI}  # every case: show and generate are cheap
CLI_SAMPLE_DEFAULT = 4  # cases per reader whose valid variants run a simulation


@pytest.mark.parametrize("reader", sorted(READERS))
def test_fuzz_reader_cli(seeds, reader: str) -> None:
    """Through the CLI (CliRunner): exit 0 or 2; on 2 one stderr line naming the file, no
    traceback, no output file; inputs unchanged."""
    _fuzz(seeds, reader, CLI_SAMPLE.get(reader, CLI_SAMPLE_DEFAULT), _cli)


@pytest.mark.fuzz_full
@pytest.mark.parametrize("reader", sorted(READERS))
def test_fuzz_reader_cli_full(seeds, reader: str) -> None:
    """The long run of ``test_fuzz_reader_cli``."""
    _fuzz(seeds, reader, 10 * CLI_SAMPLE.get(reader, 10), _cli)


@pytest.mark.parametrize("reader", sorted(READERS))
def test_reader_subprocess_sample(seeds, reader: str) -> None:
    """One file per reader with a junk line appended, through a real ``python -m kinteach``
    process: exit 2, one stderr line naming the file, no traceback, no output."""
    seed = _seed_bytes(seeds, reader)
    code = _cli(seeds, reader, ("insert junk", seed + b"\n[[[,\n"), subprocess_run=True)
    assert code == 2
