"""RunLogWriter: determinism, pipes, interruption, Foxglove schema, flat memory."""

from __future__ import annotations

import io
import json
import os
import threading
import tracemalloc
from pathlib import Path

import pytest
from runlog_fixture import META, write_run, write_steps

from kinteach.errors import DivergenceError, InputError
from kinteach.record import RunLog, RunLogWriter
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

    def write(self, b) -> int:  # noqa: ANN001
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
    with pytest.raises(type(exc)):
        with RunLogWriter(p, metadata=META) as w:
            write_steps(w, 20)
            raise exc
    log = RunLog.open(p)
    assert log.status == status
    assert log.topic_counts()["/joint_state"] == 20
    assert not [x for x in tmp_path.iterdir() if x.name.endswith(".tmp")]


def test_input_error_leaves_nothing(tmp_path: Path) -> None:
    """Bad input inside ``with`` (exit 2) leaves no output file and no temp file."""
    p = tmp_path / "r.mcap"
    with pytest.raises(InputError):
        with RunLogWriter(p) as w:
            write_steps(w, 5)
            raise InputError("bad teach script", path="x.toml")
    assert list(tmp_path.iterdir()) == []


def test_closed_log_reopens_and_writes_are_refused(tmp_path: Path) -> None:
    """After close, RunLog.open reads it; close is idempotent; further writes fail."""
    p = tmp_path / "r.mcap"
    w = RunLogWriter(p, metadata=META)
    write_steps(w, 3)
    w.close()
    w.close()
    assert RunLog.open(p).status == "ok"
    with pytest.raises(ValueError, match="closed"):
        w.interaction(1.0, "ee", True, 1.0)


def test_tf_messages_follow_foxglove_schema(tmp_path: Path) -> None:
    """Every /tf message validates against foxglove.FrameTransforms; times are sec/nsec."""
    jsonschema = pytest.importorskip("jsonschema")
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
    jsonschema = pytest.importorskip("jsonschema")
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
        RunLogWriter(io.BytesIO(), metadata={"format": "x"})
    with pytest.raises(ValueError, match="str"):
        RunLogWriter(io.BytesIO(), metadata={"steps": 3})  # type: ignore[dict-item]
    w = RunLogWriter(io.BytesIO())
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
        with RunLogWriter(p) as w:
            for k in range(MEMORY_MESSAGES):
                w.interaction(k * 1e-3, "ee", k % 7 == 0, 1.5)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < MEMORY_PEAK_BYTES, peak
    assert RunLog.open(p).topic_counts()["/interaction"] == MEMORY_MESSAGES
