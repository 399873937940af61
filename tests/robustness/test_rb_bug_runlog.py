"""Regression: corrupt MCAP run logs read as demos gave struct.error, ZstdError, MemoryError or
UnicodeDecodeError tracebacks instead of an InputError naming the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from kinteach.demo.readers import read_demo
from kinteach.errors import InputError


def _corrupt(seed: bytes, kind: str) -> bytes:
    if kind == "truncated length":  # record opcode then half of its 8-byte length
        return seed[:10]
    if kind == "flipped chunk byte":  # inside the first zstd chunk
        i = seed.index(b"zstd") + 40
        return seed[:i] + bytes([seed[i] ^ 0xFF]) + seed[i + 1 :]
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["truncated length", "flipped chunk byte"])
def test_corrupt_run_log_is_input_error(seeds, tmp_path: Path, kind: str) -> None:  # noqa: ANN001
    """A truncated record length or a corrupted zstd chunk gives one InputError line naming
    the file."""
    p = tmp_path / "bad.mcap"
    p.write_bytes(_corrupt(seeds["mcap"].read_bytes(), kind))
    with pytest.raises(InputError) as e:
        read_demo(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)
