"""RunLogWriter: determinism, pipes, interruption, Foxglove schema, flat memory."""

from __future__ import annotations

import io
import json
import math
import os
import threading
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from runlog_fixture import META, write_run, write_steps

from kinteach.errors import DivergenceError, InputError
from kinteach.record import RunLog, open_run_log
from kinteach.record.schemas import FRAME_TRANSFORMS

MEMORY_MESSAGES = 200_000
# measured 4.05 MB at both 50k and 200k messages: the 1 MiB chunk buffer, its copy and the
# chunk's message index; the messages themselves are ~11 MB of JSON
MEMORY_PEAK_BYTES = 8 << 20


def test_same_inputs_same_bytes(tmp_path: Path) -> None:
    """Two runs with the same calls give byte-identical files."""
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_run(a)
    write_run(b)
    assert a.read_bytes() == b.read_bytes()


def test_refuses_overwrite_without_force(tmp_path: Path) -> None:
    """An existing file is kept unless force=True."""
    p = tmp_path / "r.mcap"
    p.write_bytes(b"keep")
    with pytest.raises(InputError, match="exists"):
        write_run(p)
    assert p.read_bytes() == b"keep"
    write_run(p, force=True)
    assert RunLog.open(p).status == "ok"


class NonSeekable(io.RawIOBase):
    """A write-only stream with no tell/seek, like a pipe."""

    def __init__(self) -> None:
        self.chunks: list[bytes] = []

    def writable(self) -> bool:
        return True

    def write(self, b) -> int:
        self.chunks.append(bytes(b))
        return len(b)

    def tell(self) -> int:
        raise OSError("not seekable")


def test_pipe_and_non_seekable_stream(tmp_path: Path) -> None:
    """Writing to an os.pipe and to a stream without tell() gives the same bytes as a file."""
    ref = tmp_path / "ref.mcap"
    write_run(ref)
    s = NonSeekable()
    write_run(s)
    assert b"".join(s.chunks) == ref.read_bytes()

    r, w = os.pipe()
    got: list[bytes] = []

    def drain() -> None:
        with os.fdopen(r, "rb") as f:
            got.append(f.read())

    th = threading.Thread(target=drain)
    th.start()
    with os.fdopen(w, "wb") as f:
        write_run(f)
    th.join()
    assert got[0] == ref.read_bytes()


@pytest.mark.parametrize(
    ("exc", "status"),
    [
        (RuntimeError("bug"), "interrupted"),
        (KeyboardInterrupt(), "interrupted"),
        (DivergenceError("nan"), "diverged"),
    ],
)
def test_exception_leaves_readable_log(tmp_path: Path, exc: BaseException, status: str) -> None:
    """An exception inside ``with`` finishes the file with its status and re-raises."""
    p = tmp_path / "r.mcap"
    with pytest.raises(type(exc)), open_run_log(p, metadata=META) as w:
        write_steps(w, 20)
        raise exc
    log = RunLog.open(p)
    assert log.status == status
    assert log.topic_counts()["/joint_state"] == 20
    assert not [x for x in tmp_path.iterdir() if x.name.endswith(".tmp")]


def test_input_error_leaves_nothing(tmp_path: Path) -> None:
    """Bad input inside ``with`` (exit 2) leaves no output file and no temp file."""
    p = tmp_path / "r.mcap"
    with pytest.raises(InputError), open_run_log(p) as w:
        write_steps(w, 5)
        raise InputError("bad teach script", path="x.toml")
    assert list(tmp_path.iterdir()) == []


def test_closed_log_reopens_and_writes_are_refused(tmp_path: Path) -> None:
    """After close, RunLog.open reads it; close is idempotent; further writes fail."""
    p = tmp_path / "r.mcap"
    w = open_run_log(p, metadata=META)
    write_steps(w, 3)
    w.close()
    w.close()
    assert RunLog.open(p).status == "ok"
    with pytest.raises(ValueError, match="closed"):
        w.interaction(1.0, "ee", True, 1.0)


def test_tf_messages_follow_foxglove_schema(tmp_path: Path) -> None:
    """Every /tf message validates against foxglove.FrameTransforms; times are sec/nsec."""
    import jsonschema

    p = tmp_path / "r.mcap"
    write_run(p, steps=30)
    t, msgs = RunLog.open(p).messages("/tf")
    for ti, m in zip(t, msgs, strict=True):
        jsonschema.validate(m, FRAME_TRANSFORMS)
        stamp = m["transforms"][0]["timestamp"]
        assert stamp["sec"] * 10**9 + stamp["nsec"] == round(ti * 1e9)
    assert {tf["child_frame_id"] for tf in msgs[0]["transforms"]} == {"base", "link1"}


def test_every_message_validates_against_its_schema(tmp_path: Path) -> None:
    """Each topic's stored JSON Schema accepts every message on it."""
    import jsonschema
    from mcap.reader import make_reader

    p = tmp_path / "r.mcap"
    write_run(p, steps=20)
    with open(p, "rb") as f:
        for schema, channel, msg in make_reader(f).iter_messages():
            assert schema is not None and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            jsonschema.validate(json.loads(msg.data), json.loads(schema.data))


def test_bad_times_and_metadata_are_errors(tmp_path: Path) -> None:
    """Negative or NaN times and non-string or reserved metadata raise ValueError."""
    with pytest.raises(ValueError, match="reserved"):
        open_run_log(io.BytesIO(), metadata={"format": "x"})
    with pytest.raises(ValueError, match="str"):
        open_run_log(io.BytesIO(), metadata={"steps": 3})  # type: ignore[dict-item]
    w = open_run_log(io.BytesIO())
    for t in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="log time"):
            w.interaction(t, "ee", False, 0.0)


@pytest.mark.slow  # ~10 s: tracemalloc slows every allocation
def test_memory_stays_flat(tmp_path: Path) -> None:
    """200k messages streamed to disk keep the traced peak under a fixed bound (the chunk
    buffer), below the ~11 MB of JSON the messages themselves take."""
    p = tmp_path / "big.mcap"
    tracemalloc.start()
    try:
        with open_run_log(p) as w:
            for k in range(MEMORY_MESSAGES):
                w.interaction(k * 1e-3, "ee", k % 7 == 0, 1.5)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < MEMORY_PEAK_BYTES, peak
    assert RunLog.open(p).topic_counts()["/interaction"] == MEMORY_MESSAGES


def _raw_messages(data: bytes) -> list[tuple[str, bytes]]:
    from mcap.reader import make_reader

    return [(c.topic, m.data) for _s, c, m in make_reader(io.BytesIO(data)).iter_messages()]


def test_templates_give_the_bytes_of_json_dumps() -> None:
    """The hand-built topic JSON equals ``dumps`` of the documented payload (sorted keys,
    float repr, null for NaN/inf), for numpy arrays, lists of ints, numpy scalars, names with
    quotes, non-ASCII and %, and the xyzquat /tf path equals the mapping one."""
    import numpy as np

    from kinteach.record.jsontext import dumps

    nan, inf = float("nan"), float("inf")
    q = np.array([0.1, -2.5e-7, 3.0])
    buf = io.BytesIO()
    with open_run_log(buf) as w:
        w.joint_state(0.0, ("j%1", 'j"2', "j\u00e93"), q, [1, 2, 3], (np.float64(0.5), nan, -inf))
        w.joint_state(0.01, ("a",), [1e300], [-0.0], [2])
        w.frames(
            0.01,
            {
                "z%s": ([1, 2, 3], (1.0, 0.0, 0.0, 0.0), None, None),
                "a": (q, [0.5] * 4, [0.0, 0.0, 1.0], np.array([0.5, 0.5, 0.5, 0.5])),
            },
        )
        w.frames(0.02, {"a": ([nan, 0, 0], [1, 0, 0, 0], [0, 0, 0], None)})
        w.wrench(
            0.02,
            applied=[
                {"frame": "ee", "point": [0, 0, 0], "force": [1, 2, 3], "label": "force[0]"},
                {"frame": "e%2", "point": np.ones(3), "force": np.array([0.0, 0.0, -20.0])},
            ],
            tau_ext_est=q,
            f_est=[0.0, 1.0, 2.0],
            contact_link="link_7",
        )
        w.wrench(0.03, applied=[], tau_ext_est=None, f_est=None, contact_link=None)
        w.interaction(0.03, "ee", np.True_, np.float64(5.5))
        X = np.array([[0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0], [1.0, 2.0, 3.0, 0.5, 0.5, 0.5, 0.5]])
        w.transforms_xyzquat(0.04, "world", ("l1", "l%2"), X)
        w.transforms(
            0.04,
            "world",
            {"l1": (X[0, :3], X[0, [6, 3, 4, 5]]), "l%2": (X[1, :3], X[1, [6, 3, 4, 5]])},
        )
    got = _raw_messages(buf.getvalue())

    def pose(p, quat, rp, rq):
        p = [float(v) for v in p]
        rp = None if rp is None else [float(v) for v in rp]
        return {
            "pos": p,
            "quat": [float(v) for v in quat],
            "ref_pos": rp,
            "ref_quat": None if rq is None else [float(v) for v in rq],
            "error_m": None if rp is None else math.dist(p, rp),
        }

    expected = [
        (
            "/joint_state",
            {
                "names": ["j%1", 'j"2', "j\u00e93"],
                "q": q.tolist(),
                "qd": [1.0, 2.0, 3.0],
                "tau": [0.5, nan, -inf],
            },
        ),
        ("/joint_state", {"names": ["a"], "q": [1e300], "qd": [-0.0], "tau": [2.0]}),
        (
            "/frames",
            {
                "frames": {
                    "z%s": pose([1, 2, 3], (1, 0, 0, 0), None, None),
                    "a": pose(q, [0.5] * 4, [0, 0, 1], [0.5] * 4),
                }
            },
        ),
        ("/frames", {"frames": {"a": pose([nan, 0, 0], [1, 0, 0, 0], [0, 0, 0], None)}}),
        (
            "/wrench",
            {
                "applied": [
                    {
                        "frame": "ee",
                        "point": [0.0] * 3,
                        "force": [1.0, 2.0, 3.0],
                        "label": "force[0]",
                    },
                    {"frame": "e%2", "point": [1.0] * 3, "force": [0.0, 0.0, -20.0]},
                ],
                "applied_total": [1.0, 2.0, -17.0],
                "applied_norm": math.hypot(1.0, 2.0, -17.0),
                "tau_ext_est": q.tolist(),
                "f_est": [0.0, 1.0, 2.0],
                "f_est_norm": math.hypot(0.0, 1.0, 2.0),
                "contact_link": "link_7",
            },
        ),
        (
            "/wrench",
            {
                "applied": [],
                "applied_total": [0.0] * 3,
                "applied_norm": 0.0,
                "tau_ext_est": None,
                "f_est": None,
                "f_est_norm": None,
                "contact_link": None,
            },
        ),
        ("/interaction", {"frame": "ee", "active": True, "force_norm": 5.5}),
    ]
    tf = {
        "transforms": [
            {
                "timestamp": {"sec": 0, "nsec": 40_000_000},
                "parent_frame_id": "world",
                "child_frame_id": name,
                "translation": dict(zip("xyz", row[:3], strict=True)),
                "rotation": dict(zip("xyzw", row[3:], strict=True)),
            }
            for name, row in zip(("l1", "l%2"), X.tolist(), strict=True)
        ]
    }
    expected += [("/tf", tf), ("/tf", tf)]
    assert [topic for topic, _ in got] == [topic for topic, _ in expected]
    for (topic, data), (_, payload) in zip(got, expected, strict=True):
        assert data == dumps(payload), topic


def test_tube_template_gives_the_dumps_bytes() -> None:
    """/tube's template writes exactly what ``dumps`` writes for the same dict (sorted keys,
    repr floats, null for None, NaN and inf), for numpy and Python numbers."""
    import io

    from kinteach.record.jsontext import dumps

    w = open_run_log(io.BytesIO())
    bodies: list[bytes] = []
    w._write_json = lambda topic, ns, data: bodies.append(data)  # type: ignore[method-assign]
    cases = [
        ("ee", 0.01, 0.02, None, None),
        ("r_elbow", np.float64(1e-17), 3.0, 0.25, np.inf),
        ("t\u00f6rso", math.nan, 1, None, 0.5),
        ('we"ird\\', -0.0, 1e300, -math.inf, 7),
    ]
    for frame, dt_, rt, dr, rr in cases:
        w.tube(0.5, frame, dt_, rt, dr, rr)
        ref = {"frame": frame, "deviation_t": float(dt_), "radius_t": float(rt),
               "deviation_r": None if dr is None else float(dr),
               "radius_r": None if rr is None else float(rr)}  # fmt: skip
        assert bodies[-1] == dumps(ref)


def test_the_writer_class_writes_here_and_only_the_factory_chooses(tmp_path: Path) -> None:
    """``RunLogWriter(path)`` is a synchronous writer even where ``open_run_log(path)`` would
    hand the work to a log process: the class never returns another one, the factory is the
    one place that chooses."""
    from kinteach.record import RunLogWriter
    from kinteach.record.factory import background_wanted

    path = tmp_path / "direct.mcap"
    with RunLogWriter(path) as w:
        assert type(w) is RunLogWriter
        w.interaction(0.0, "ee", False, 0.0)
    assert RunLog.open(path).status == "ok"
    if background_wanted(tmp_path / "other.mcap"):
        with open_run_log(tmp_path / "other.mcap") as w:
            assert type(w) is not RunLogWriter
