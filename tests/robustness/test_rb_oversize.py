"""Oversize inputs (issue 13, item 4): each is refused with one InputError line naming the
file, within ``REFUSE_S`` of work and under ``REFUSE_MB`` of peak memory for the whole
process (interpreter and imports included), measured in a fresh child process per case.

Before, these hung or ran out of memory: a CSV of 10^7 rows (6 GB at 60 s), a 1 GB CSV line
(36 s, 8 GB, the cell echoed), a teach script of 10^6 [[force]] tables (1.6 GB), a primitive
with 1500 states (58 s in generate), one with time means x 1e6 (7.8 GB, MemoryError).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rb_helpers as rb

REFUSE_S = 1.0
REFUSE_MB = 200
MAX_MESSAGE = 300  # characters: the message quotes no more than a short excerpt

CHILD = """
import json, sys, time
from kinteach.errors import InputError
import kinteach.demo.readers, kinteach.primitive.io, kinteach.teach.script
from kinteach.demo.readers import read_demo
from kinteach.primitive import load_primitive
from kinteach.teach.script import load_teach_script
def _hwm():  # peak RSS of this process image, MB (ru_maxrss would carry the parent's over exec)
    return [int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmHWM")][0] / 1024
from kinteach.retarget.markers import read_markers
from kinteach.control.tube_controller import load_tube_config
from kinteach.sim.config import load_controller_config
call = {"demo": read_demo, "primitive": load_primitive, "teach": load_teach_script,
        "markers": read_markers, "tube": load_tube_config,
        "controller": lambda p: load_controller_config(p, "ttc", {})}[sys.argv[1]]
t0 = time.perf_counter()
try:
    call(sys.argv[2])
    msg = None
except InputError as e:
    msg = str(e)
dt = time.perf_counter() - t0
rss = _hwm()
print(json.dumps({"message": msg, "s": dt, "mb": rss}))
"""


def _measure(kind: str, path: Path) -> dict:
    r = subprocess.run(
        [sys.executable, "-c", CHILD, kind, str(path)], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _csv_rows(p: Path) -> None:
    with open(p, "wb") as f:
        f.write(b"t,x,y,z\n")
        block = b"".join(b"%d,0,0,0\n" % k for k in range(100_000))
        for _ in range(100):  # 10^7 rows (t repeats: never parsed)
            f.write(block)


def _csv_line(p: Path, size: int) -> None:
    with open(p, "wb") as f:
        f.write(b"t,x\n0,")
        f.write(b"1" * size)
        f.write(b"\n")


def _csv_sparse(p: Path) -> None:
    with open(p, "wb") as f:
        f.write(b"t,x\n0,")
    with open(p, "r+b") as f:
        f.truncate(1 << 30)  # a 1 GB line of NUL bytes, sparse on disk


def _teach(p: Path, n: int) -> None:
    entry = (
        '[[force]]\nframe = "ee"\nstart = 0.0\nstop = 1.0\ndirection = [0.0, 0.0, 1.0]\n'
        "magnitude = 1.0\n"
    )
    p.write_text('name = "many"\n' + entry * n)


def _primitive(
    p: Path,
    seed: Path,
    *,
    states: int | None = None,
    time_scale: float = 1.0,
    mean: float | None = None,
) -> None:
    from kinteach.primitive.io import content_hash

    doc = json.loads(seed.read_text())
    m = doc["model"]
    D = len(doc["dims"])
    if states is not None:
        N = states
        A = np.eye(N) * 0.99 + np.eye(N, k=1) * 0.01
        A[-1, -1] = 1.0
        m["initial"] = [1.0] + [0.0] * (N - 1)
        m["transition"] = A.tolist()
        m["means"] = [[0.01 * i] + [0.0] * D for i in range(N)]
        m["covariances"] = [np.eye(D + 1).tolist()] * N
    for row in m["means"]:
        row[0] *= time_scale
        if mean is not None:
            row[1] = mean
    doc.pop("content_sha256")
    doc["content_sha256"] = content_hash(doc)
    p.write_text(json.dumps(doc))


CASES = {
    "CSV of 10^7 rows": ("demo", "big.csv", _csv_rows),
    "CSV line of 8 MB": ("demo", "line.csv", lambda p: _csv_line(p, 8 << 20)),
    "CSV of 1 GB (one line)": ("demo", "huge.csv", _csv_sparse),
    "NPZ of 10^7 samples": ("demo", "big.npz", None),
    "teach script of 10^6 [[force]]": ("teach", "many.toml", lambda p: _teach(p, 1_000_000)),
    "teach script of 1001 [[force]]": ("teach", "some.toml", lambda p: _teach(p, 1001)),
    "marker CSV of 10^7 rows": ("markers", "markers.csv", _csv_rows),
    "tube config of 2 MB": ("tube", "tube.toml", lambda p: p.write_text("x = 1\n" * 400_000)),
    "controller config of 2 MB": (
        "controller",
        "ttc.toml",
        lambda p: p.write_text("x = 1\n" * 400_000),
    ),
    "primitive of 1500 states": ("primitive", "p1500.json", None),
    "primitive with time means x 1e6": ("primitive", "slow.json", None),
    "primitive with means 1e308": ("primitive", "far.json", None),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_oversize_input_is_refused_fast_and_small(seeds, tmp_path: Path, case: str) -> None:
    """The oversize input gives one InputError line naming the file (quoting at most a short
    excerpt), within a second and under 200 MB of peak memory."""
    kind, name, make = CASES[case]
    p = tmp_path / name
    if name == "big.npz":
        np.savez_compressed(
            p,
            t=np.arange(10_000_000) * 0.01,
            data=np.zeros((10_000_000, 3)),
            columns=np.array(["x", "y", "z"]),
        )
    elif name == "p1500.json":
        _primitive(p, seeds["primitive"], states=1500)
    elif name == "slow.json":
        _primitive(p, seeds["primitive"], time_scale=1e6)
    elif name == "far.json":
        _primitive(p, seeds["primitive"], mean=1e308)
    else:
        make(p)
    r = _measure(kind, p)
    msg = r["message"]
    assert msg is not None, f"{case} was accepted"
    assert str(p) in msg and "\n" not in msg and len(msg) < MAX_MESSAGE + len(str(p)), msg
    assert r["s"] < REFUSE_S and r["mb"] < REFUSE_MB, r
    rb.record(
        "limits",
        case,
        f"refused in {r['s']:.2f} s, peak {r['mb']:.0f} MB",
        "InputError, one line naming the file",
    )
    print(f"{case}: {r['s']:.3f} s, {r['mb']:.0f} MB: {msg[len(str(p)) + 2 :]}")
