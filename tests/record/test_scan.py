"""Validated reading of run logs (kinteach/record/scan.py): CRCs, bounds, truncation.

Each test damages a real kinteach run log the way a disk, a network copy or an attacker would,
and checks that reading refuses it with one InputError line naming the file and the record, or
(truncation) reads what is complete and says so.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import Chunk

from kinteach.errors import InputError
from kinteach.record import RunLog, open_run_log
from kinteach.record.scan import MAX_CHUNK_BYTES

REFUSE_S = 1.0  # the bound on a refusal's wall time
REFUSE_MB = 200  # ... and on its peak memory (a whole CLI process)
CHUNK = 0x06


def _log(path: Path, n: int = 600) -> Path:
    t = np.arange(n) * 0.01
    with open_run_log(path, metadata={"robot": "lwr4", "frame": "ee"}) as w:
        for ti in t:
            x = (0.4 + 0.1 * ti, 0.0, 0.5)
            w.frames(float(ti), {"ee": (x, (1.0, 0.0, 0.0, 0.0), x, (1.0, 0.0, 0.0, 0.0))})
            w.interaction(float(ti), "ee", bool(1.0 <= ti < 2.0), 0.0)
        w.summary({"status": "ok", "steps": n})
    return path


def _records(raw: bytes) -> list[tuple[int, int, int]]:
    """(opcode, offset, total length) of the top-level records."""
    out, pos = [], 8
    while pos < len(raw) - 8:
        op, n = raw[pos], struct.unpack_from("<Q", raw, pos + 1)[0]
        out.append((op, pos, 9 + n))
        pos += 9 + n
    return out


def _chunks(raw: bytes) -> list[tuple[int, int]]:
    return [(pos, n) for op, pos, n in _records(raw) if op == CHUNK]


@pytest.fixture
def log(tmp_path: Path) -> Path:
    return _log(tmp_path / "run.mcap")


def _refused(path: Path, *words: str) -> str:
    with pytest.raises(InputError) as e:
        RunLog.open(path)
    msg = str(e.value)
    assert str(path) in msg and "\n" not in msg
    for w in words:
        assert w in msg, msg
    return msg


def test_a_flipped_byte_inside_a_chunk_is_refused(log: Path) -> None:
    """One flipped bit in a chunk's compressed bytes: refused, naming the chunk's record (it
    was accepted silently before, with two messages changed)."""
    raw = bytearray(log.read_bytes())
    pos, n = _chunks(bytes(raw))[0]
    raw[pos + n - 100] ^= 0x04
    log.write_bytes(bytes(raw))
    _refused(log, "corrupt run log", f"at byte {pos}")


def test_a_chunk_length_beyond_the_address_space_is_refused(log: Path) -> None:
    """A chunk whose records length reads as ~1.3e19 bytes (a flipped high byte; found by the
    fuzz_full run as an OverflowError from mcap's reader): refused as an unreadable chunk."""
    raw = bytearray(log.read_bytes())
    pos, _n = _chunks(bytes(raw))[0]
    head = pos + 9 + 8 + 8 + 8 + 4  # opcode, length, start/end time, size, CRC
    (name_len,) = struct.unpack_from("<I", raw, head)
    at = head + 4 + name_len  # the records' length field (uint64)
    raw[at : at + 8] = struct.pack("<Q", 12733083521459948025)
    log.write_bytes(bytes(raw))
    _refused(log, "corrupt run log", "unreadable chunk")


def test_garbled_chunk_crcs_are_refused(log: Path) -> None:
    """Every chunk CRC set to garbage: refused with 'chunk CRC mismatch'."""
    raw = bytearray(log.read_bytes())
    for pos, _n in _chunks(bytes(raw)):
        raw[pos + 9 + 24 : pos + 9 + 28] = b"\xde\xad\xbe\xef"
    log.write_bytes(bytes(raw))
    _refused(log, "chunk CRC mismatch")


def test_a_flipped_byte_in_an_attachment_is_refused(log: Path) -> None:
    """A flipped byte in the summary attachment: refused with 'attachment CRC mismatch'.
    (Metadata records have no CRC of their own and mcap's writer leaves the data-section CRC
    at 0, "not computed": docs/limits.md says so.)"""
    raw = bytearray(log.read_bytes())
    i = raw.index(b'"steps"')
    raw[i + 1] ^= 0x01
    log.write_bytes(bytes(raw))
    _refused(log, "attachment CRC mismatch")


def _with_chunk(raw: bytes, chunk: Chunk) -> bytes:
    b = RecordBuilder()
    chunk.write(b)
    pos, n = _chunks(raw)[0]
    return raw[:pos] + b.end() + raw[pos + n :]


def _bomb(size: int, claim: int | None = None) -> Chunk:
    zeros = bytes(size)
    return Chunk(
        compression="zstd",
        data=zstandard.ZstdCompressor(level=19).compress(zeros),
        message_end_time=0,
        message_start_time=0,
        uncompressed_crc=zlib.crc32(zeros),
        uncompressed_size=size if claim is None else claim,
    )


@pytest.mark.parametrize(
    ("what", "chunk", "words"),
    [
        ("above the absolute cap", lambda: _bomb(MAX_CHUNK_BYTES + 1), "at most"),
        ("above the ratio", lambda: _bomb(20 << 20), "decompression bomb"),
        ("inflating past its claim", lambda: _bomb(4 << 20, claim=1000), "claims 1000"),
    ],
)
def test_decompression_bombs_are_refused(log: Path, what: str, chunk, words: str) -> None:
    """A chunk that claims or yields more than the caps allow is refused before it is
    inflated (or as soon as it passes its claim), with a CRC that matches its bytes."""
    log.write_bytes(_with_chunk(log.read_bytes(), chunk()))
    t0 = time.perf_counter()
    _refused(log, words)
    assert time.perf_counter() - t0 < REFUSE_S


def test_zeros_inside_a_chunk_are_not_walked(log: Path) -> None:
    """An uncompressed chunk of 8 MiB of zero bytes with a matching CRC (the old reader
    walked it 9 bytes at a time) is refused at its first record, within a second."""
    zeros = bytes(8 << 20)
    c = Chunk("", zeros, 0, 0, zlib.crc32(zeros), len(zeros))  # uncompressed: no ratio
    log.write_bytes(_with_chunk(log.read_bytes(), c))
    t0 = time.perf_counter()
    _refused(log, "opcode 0x00")
    assert time.perf_counter() - t0 < REFUSE_S


def test_bomb_through_the_cli_is_fast_and_small(tmp_path: Path, log: Path) -> None:
    """``inspect`` on the 58 KB-style bomb (a chunk claiming 1.5 GB of zeros): exit 2, one
    line, within a second of work and under 200 MB of peak memory for the whole process."""
    c = _bomb(32 << 20, claim=1_500_000_000)
    log.write_bytes(_with_chunk(log.read_bytes(), c))
    r = _cli(["inspect", str(log), "--json"])
    assert r["code"] == 2 and r["lines"] == 1 and str(log) in r["err"], r
    assert r["work_s"] < REFUSE_S and r["rss_mb"] < REFUSE_MB, r
    print(f"bomb refused in {r['work_s']:.3f} s, peak RSS {r['rss_mb']:.0f} MB")


def _cli(args: list[str]) -> dict:
    """Run ``kinteach ARGS`` in a child; its exit code, stderr, work time (after the
    imports, which a loaded machine makes slow) and peak RSS."""
    code = (
        "import sys, time\n"
        "from kinteach.cli.main import main\n"
        "import kinteach.record.scan, kinteach.record.report, kinteach.demo.readers\n"
        "t0 = time.perf_counter()\n"
        "try:\n    main(sys.argv[1:])\n"
        "except SystemExit as e:\n    c = e.code\n"
        "rss = [int(x.split()[1]) for x in open('/proc/self/status')\n"
        "       if x.startswith('VmHWM')][0] / 1024\n"
        "sys.stderr.write(f'@@{c} {time.perf_counter() - t0} {rss}\\n')\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "CI": "1"},
    )
    *lines, stats = p.stderr.strip().splitlines()
    c, work, rss = stats[2:].split()
    return {
        "code": int(c),
        "err": "\n".join(lines),
        "lines": len(lines),
        "work_s": float(work),
        "rss_mb": float(rss),
        "out": p.stdout,
    }


def test_a_complete_log_reads_clean(log: Path) -> None:
    """The undamaged log opens with no truncation and status ok (the checks pass on it)."""
    r = RunLog.open(log)
    assert r.truncated is False and r.status == "ok"
    assert r.topic_counts()["/frames"] == 600
