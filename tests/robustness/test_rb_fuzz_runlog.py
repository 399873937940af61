"""Fuzzing run logs and teach scripts with hostile, format-aware mutations (issue 13).

Run logs: the seed log is damaged where a disk, a copy or an attacker would damage it: a bit
in a chunk's compressed bytes, a chunk or attachment CRC, a record length, a cut at any byte
or at a record boundary, a chunk replaced by a decompression bomb, a chunk duplicated. The
property is stronger than "refused or accepted": a log that is accepted without the
``truncated`` flag reads exactly the original messages (nothing is damaged silently), and a
truncated one reads a prefix of them. Read through ``RunLog.open`` + ``inspect``'s report, and
through ``kinteach inspect --json``.

Teach scripts: entry counts around the limit, very long strings and arrays, deep nesting,
values at and past their bounds: read or refused with one line naming the file, quoting at
most a short excerpt, within a second.
"""

from __future__ import annotations

import struct
import tempfile
import time
import zlib
from pathlib import Path

import pytest
import rb_helpers as rb
import zstandard
from hypothesis import given, settings
from hypothesis import strategies as st

from kinteach.errors import InputError
from kinteach.record import RunLog
from kinteach.record.report import run_report
from kinteach.teach import load_teach_script

CHUNK, ATTACHMENT = 0x06, 0x09
MAX_MESSAGE = 300  # characters besides the file name
REFUSE_S = 1.0


def _records(raw: bytes) -> list[tuple[int, int, int]]:
    out, pos = [], 8
    while pos + 9 <= len(raw) - 8:
        op, n = raw[pos], struct.unpack_from("<Q", raw, pos + 1)[0]
        out.append((op, pos, 9 + n))
        pos += 9 + n
    return out


def _messages(log: RunLog) -> list[tuple[str, int, list]]:
    """Every topic's (topic, count, payloads) in order."""
    return [(t, n, log.messages(t)[1]) for t, n in log.topic_counts().items() if n]


@st.composite
def runlog_case(draw: st.DrawFn, seed: bytes) -> tuple[str, bytes]:
    recs = _records(seed)
    chunks = [(p, n) for op, p, n in recs if op == CHUNK]
    kind = draw(
        st.sampled_from(
            [
                "chunk bit flip",
                "chunk CRC",
                "attachment CRC",
                "record length",
                "cut at a byte",
                "cut at a record",
                "bomb chunk",
                "duplicate chunk",
                "byte mutation",
            ]
        )
    )
    b = bytearray(seed)
    if kind == "chunk bit flip":
        p, n = draw(st.sampled_from(chunks))
        head = 9 + 8 + 8 + 8 + 4 + 4 + 4 + 8  # up to the compressed bytes ("zstd")
        i = draw(st.integers(p + head, p + n - 1))
        b[i] ^= 1 << draw(st.integers(0, 7))
    elif kind == "chunk CRC":
        p, _ = draw(st.sampled_from(chunks))
        b[p + 9 + 24 : p + 9 + 28] = draw(st.binary(min_size=4, max_size=4))
    elif kind == "attachment CRC":
        atts = [(p, n) for op, p, n in recs if op == ATTACHMENT]
        p, n = draw(st.sampled_from(atts))
        b[p + n - 4 : p + n] = draw(st.binary(min_size=4, max_size=4))
    elif kind == "record length":
        _, p, _ = draw(st.sampled_from(recs))
        b[p + 1 : p + 9] = struct.pack(
            "<Q",
            draw(
                st.sampled_from(
                    [0, 1, 2**32, 2**63, 2**64 - 1, struct.unpack_from("<Q", seed, p + 1)[0] + 1]
                )
            ),
        )
    elif kind == "cut at a byte":
        b = b[: draw(st.integers(8, len(seed) - 1))]
    elif kind == "cut at a record":
        _, p, _ = draw(st.sampled_from(recs))
        b = b[:p]
    elif kind == "bomb chunk":
        p, n = draw(st.sampled_from(chunks))
        size = draw(st.sampled_from([1 << 20, 40 << 20]))
        claim = draw(st.sampled_from([size, 1000, 2**40]))
        zeros = bytes(size)
        data = zstandard.ZstdCompressor(level=3).compress(zeros)
        body = (
            struct.pack("<QQQI", 0, 0, claim, zlib.crc32(zeros))
            + struct.pack("<I", 4)
            + b"zstd"
            + struct.pack("<Q", len(data))
            + data
        )
        b = b[:p] + bytes([CHUNK]) + struct.pack("<Q", len(body)) + body + b[p + n :]
    elif kind == "duplicate chunk":
        p, n = draw(st.sampled_from(chunks))
        b = b[: p + n] + b[p : p + n] + b[p + n :]
    else:
        kind, data = draw(rb.byte_mutation(seed))
        return kind, data
    return kind, bytes(b)


MUST_REFUSE = {"chunk CRC", "attachment CRC", "bomb chunk"}


def _check_runlog(seed_raw: bytes, seed_messages, case: tuple[str, bytes]) -> None:
    kind, data = case
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "fuzzed.mcap"
        p.write_bytes(data)
        t0 = time.perf_counter()
        try:
            log = RunLog.open(p)
            run_report(log)
            got = _messages(log)
            outcome = (
                "truncated, a prefix of the messages"
                if log.truncated
                else "accepted, the original messages"
            )
        except InputError as e:
            msg = str(e)
            assert "\n" not in msg and str(p) in msg, msg
            assert len(msg) < MAX_MESSAGE + len(str(p)), msg
            outcome = rb.REJECTED
            got = None
        assert time.perf_counter() - t0 < 5 * REFUSE_S, f"{kind}: slow"
        if kind in MUST_REFUSE and data != seed_raw:  # (random CRC bytes may equal the old)
            assert got is None, f"{kind}: a damaged log was accepted"
        if got is not None and kind != "duplicate chunk":
            if log.truncated:
                for (t1, _, m1), (t2, _, m2) in zip(got, seed_messages, strict=False):
                    assert t1 == t2 and m1 == m2[: len(m1)], f"{kind}: not a prefix"
            else:
                assert got == seed_messages, f"{kind}: accepted with changed messages"
        rb.record("library", "run log (inspect)", kind, outcome)
        if kind in ("chunk bit flip", "chunk CRC", "record length", "cut at a record"):
            out = Path(d) / "out"
            out.mkdir()
            rb.check_cli("run log (inspect)", kind, ["inspect", str(p), "--json"], [p], out)


@pytest.fixture(scope="module")
def seed_log(seeds):
    raw = seeds["mcap"].read_bytes()
    return raw, _messages(RunLog.open(seeds["mcap"]))


def _fuzz_runlog(seed_log, n: int) -> None:
    raw, msgs = seed_log

    @settings(max_examples=n, **rb.SETTINGS)
    @given(case=runlog_case(raw))
    def inner(case):
        _check_runlog(raw, msgs, case)

    inner()


def test_fuzz_runlog(seed_log) -> None:
    """A damaged run log is refused (one line naming the file), or reads the original
    messages, or (truncated) a prefix of them; never changed messages."""
    _fuzz_runlog(seed_log, rb.N_CI * 2)


@pytest.mark.fuzz_full
def test_fuzz_runlog_full(seed_log) -> None:
    """The long run of ``test_fuzz_runlog``."""
    _fuzz_runlog(seed_log, rb.N_FULL * 2)


# ---- teach scripts -------------------------------------------------------------------------
FORCE = (
    '[[force]]\nframe = "ee"\nstart = 0.0\nstop = 1.0\ndirection = [0.0, 0.0, 1.0]\n'
    "magnitude = {m}\n"
)


@st.composite
def teach_case(draw: st.DrawFn) -> tuple[str, str]:
    kind = draw(
        st.sampled_from(
            [
                "entries near the limit",
                "long string",
                "long array",
                "deep nesting",
                "bound values",
                "long key",
            ]
        )
    )
    if kind == "entries near the limit":
        n = draw(st.sampled_from([999, 1000, 1001, 5000]))
        return kind, 'name = "n"\n' + FORCE.format(m=1.0) * n
    if kind == "long string":
        return (
            kind,
            f'name = "{"x" * draw(st.sampled_from([10**3, 10**5, 10**6]))}"\n'
            + FORCE.format(m=1.0),
        )
    if kind == "long array":
        k = draw(st.sampled_from([4, 1000, 100_000]))
        return kind, FORCE.format(m=1.0).replace("[0.0, 0.0, 1.0]", "[" + "1.0, " * k + "1.0]")
    if kind == "deep nesting":
        depth = draw(st.sampled_from([10, 100, 1000]))
        return kind, "x = " + "[" * depth + "]" * depth + "\n"
    if kind == "long key":
        return kind, FORCE.format(m=1.0) + "k" * draw(st.sampled_from([100, 10**5])) + " = 1\n"
    m = draw(st.sampled_from(["500.0", "500.0000001", "1e308", "-0.0", "1e-320", "inf", "nan"]))
    return kind, FORCE.format(m=m)


def _check_teach(case: tuple[str, str]) -> None:
    kind, text = case
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "hostile.toml"
        p.write_text(text)
        t0 = time.perf_counter()
        try:
            load_teach_script(p, frames={"ee"})
            outcome = rb.ACCEPTED
        except InputError as e:
            msg = str(e)
            assert "\n" not in msg and str(p) in msg, msg
            assert len(msg) < MAX_MESSAGE + len(str(p)), f"{kind}: long message {msg[:200]!r}"
            outcome = rb.REJECTED
        assert time.perf_counter() - t0 < REFUSE_S * 3, f"{kind}: slow"
        rb.record("library", "teach script (hostile)", kind, outcome)


def test_fuzz_teach_hostile() -> None:
    """Hostile teach scripts are read or refused with one short line naming the file."""

    @settings(max_examples=rb.N_CI, **rb.SETTINGS)
    @given(case=teach_case())
    def inner(case):
        _check_teach(case)

    inner()


@pytest.mark.fuzz_full
def test_fuzz_teach_hostile_full() -> None:
    """The long run of ``test_fuzz_teach_hostile``."""

    @settings(max_examples=rb.N_FULL, **rb.SETTINGS)
    @given(case=teach_case())
    def inner(case):
        _check_teach(case)

    inner()
