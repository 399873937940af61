"""Read-time limits (kinteach/limits.py): each bound refuses just past it and accepts at it,
with one line naming the file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from kinteach import limits
from kinteach.demo.readers import read_demo
from kinteach.errors import InputError


def _csv(p: Path, t: np.ndarray) -> Path:
    p.write_text("t,x\n" + "".join(f"{float(ti)!r},{float(np.sin(ti))!r}\n" for ti in t))
    return p


def test_line_scan_finds_the_long_line(tmp_path: Path) -> None:
    """A line one byte over the limit is refused naming its number; one at it is accepted,
    also when it straddles the scan's block boundary."""
    p = tmp_path / "a.csv"
    n = limits.MAX_LINE_BYTES
    head = b"x" * (limits.BLOCK_BYTES - 10) + b"\n"  # line 1 ends just before the boundary
    p.write_bytes(head + b"y" * n + b"\n" + b"z\n")
    limits.check_text_file(p, "CSV demo", max_bytes=1 << 30, max_line_bytes=max(n, len(head)))
    p.write_bytes(b"a\n" + b"y" * (n + 1) + b"\n")
    with pytest.raises(InputError, match=r"line 2 is longer than") as e:
        limits.check_text_file(p, "CSV demo", max_bytes=1 << 30, max_line_bytes=n)
    assert str(p) in str(e.value)


def test_line_count_limit(tmp_path: Path) -> None:
    """max_lines lines are accepted, one more is refused."""
    p = tmp_path / "a.csv"
    p.write_bytes(b"1\n" * 100)
    limits.check_text_file(p, "x", max_bytes=1 << 20, max_line_bytes=10, max_lines=100)
    with pytest.raises(InputError, match="more than 99 lines"):
        limits.check_text_file(p, "x", max_bytes=1 << 20, max_line_bytes=10, max_lines=99)


def test_time_gap_is_refused_naming_the_file(tmp_path: Path) -> None:
    """A 10 s gap in a 100 Hz demo: one InputError naming the file and the gap (it gave numpy
    warnings, then 'HMM.initial contains NaN or inf' naming no file); 100 steps pass."""
    t = np.arange(300) * 0.01
    t[150:] += 10.0
    p = _csv(tmp_path / "gap.csv", t)
    with pytest.raises(InputError, match=r"t jumps by 10\.01 s after sample 149") as e:
        read_demo(p)
    assert str(p) in str(e.value)
    t = np.arange(300) * 0.01
    t[150:] += 0.99  # a step of exactly 100 median steps
    read_demo(_csv(tmp_path / "ok.csv", t))


def _rehashed(seed: Path, out: Path, edit) -> Path:
    from kinteach.primitive.io import content_hash

    doc = json.loads(seed.read_text())
    edit(doc["model"])
    doc.pop("content_sha256")
    doc["content_sha256"] = content_hash(doc)
    out.write_text(json.dumps(doc))
    return out


PICK = Path(__file__).resolve().parents[1] / "primitives" / "pick.json"


@pytest.mark.parametrize(
    ("what", "edit", "words"),
    [
        ("means 1e308", lambda m: m["means"][0].__setitem__(1, 1e308), "model means must lie"),
        (
            "time means x 1e6",
            lambda m: [r.__setitem__(0, r[0] * 1e6) for r in m["means"]],
            "time means",
        ),
        ("sample period 1e-9", lambda m: m.__setitem__("sample_period_s", 1e-9), "sample_period_s"),
        ("sample period 1e6", lambda m: m.__setitem__("sample_period_s", 1e6), "sample_period_s"),
        ("covariance 1e200", lambda m: m["covariances"][0][1].__setitem__(1, 1e200), "covariance"),
        (
            "long generation",
            lambda m: [r.__setitem__(0, r[0] * 3000) for r in m["means"]],  # ~3e6 samples
            "samples; at most",
        ),
    ],
)
def test_primitive_value_ranges(tmp_path: Path, what: str, edit, words: str) -> None:
    """A re-hashed primitive with a value out of range is refused at load, naming the file
    (1e308 means were accepted by generate and refused by run without naming the file)."""
    from kinteach.primitive import load_primitive

    p = _rehashed(PICK, tmp_path / "p.json", edit)
    with pytest.raises(InputError, match=words) as e:
        load_primitive(p)
    assert str(e.value).startswith(str(p)) and "\n" not in str(e.value)


def test_the_shipped_primitive_is_within_every_limit() -> None:
    """The limits leave the shipped primitive alone."""
    from kinteach.primitive import load_primitive

    load_primitive(PICK)


def test_excerpt_is_short() -> None:
    """An excerpt of a long value is at most EXCERPT_CHARS characters plus quotes."""
    assert len(limits.excerpt("x" * 10_000)) <= limits.EXCERPT_CHARS + 2
    assert limits.excerpt("ab") == "'ab'"


def test_generate_dt_bounded_by_the_sample_count() -> None:
    """``generate --dt 1e-9`` asks for 1.2e10 samples: refused naming --dt (it was a
    MemoryError traceback); 1e-5 s (1.2e6 samples) is within the limit."""
    from kinteach.primitive import load_primitive
    from kinteach.primitive.ops import generate_primitive

    prim = load_primitive(PICK)
    with pytest.raises(InputError, match=r"--dt 1e-09 s = 1.\d+e\+10 samples"):
        generate_primitive(prim, dt=1e-9)
    limits.check_generated_samples(prim.model.means, prim.model.covariances, 1e-5, None)


def test_synth_count_bounded(tmp_path: Path) -> None:
    """``demos synth --count`` above MAX_SYNTH_DEMOS is refused before writing anything (10^8
    ran until killed)."""
    from kinteach.demo.synth import SynthSpec, write_demo_set

    with pytest.raises(InputError, match="--count must be in"):
        write_demo_set(SynthSpec(), tmp_path / "o", count=limits.MAX_SYNTH_DEMOS + 1, seed=0)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["URDF", "robot.toml", "mesh"])
def test_robot_description_files_are_bounded(tmp_path: Path, monkeypatch, kind: str) -> None:
    """A URDF, a robot.toml or a mesh file over its limit is refused before it is read, with
    one line naming the file (the limits are lowered here so the test writes little)."""
    from kinteach.robot import meshes, urdf
    from kinteach.robot.config import read_config

    big = tmp_path / {"URDF": "r.urdf", "robot.toml": "robot.toml", "mesh": "m.stl"}[kind]
    big.write_bytes(b" " * 4096)
    monkeypatch.setattr(limits, {"URDF": "MAX_URDF_BYTES", "robot.toml": "MAX_TOML_BYTES",
                                 "mesh": "MAX_MESH_BYTES"}[kind], 1024)  # fmt: skip
    call = {"URDF": lambda: urdf.read_urdf(big), "robot.toml": lambda: read_config(big),
            "mesh": lambda: meshes.load_mesh(big)}[kind]  # fmt: skip
    with pytest.raises(InputError, match="at most 1024") as e:
        call()
    assert str(e.value).startswith(str(big)) and "\n" not in str(e.value)
