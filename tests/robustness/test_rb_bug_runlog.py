"""Regression: corrupt MCAP run logs read as demos gave struct.error, ZstdError, MemoryError or
UnicodeDecodeError tracebacks instead of an InputError naming the file."""

from __future__ import annotations

from pathlib import Path

import pytest
import rb_helpers as rb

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
def test_corrupt_run_log_is_input_error(seeds, tmp_path: Path, kind: str) -> None:
    """A truncated record length or a corrupted zstd chunk gives one InputError line naming
    the file."""
    p = tmp_path / "bad.mcap"
    p.write_bytes(_corrupt(seeds["mcap"].read_bytes(), kind))
    with pytest.raises(InputError) as e:
        read_demo(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def _seed_log(path: Path, n: int) -> Path:
    import numpy as np
    import seed_files

    t = np.arange(n) * seed_files.DT
    s = t / t[-1]
    X = np.stack([0.4 + 0.2 * s, 0.1 * np.sin(np.pi * s), 0.5 - 0.1 * s**2], axis=1)
    seed_files.write_runlog(path, t, X)
    return path


def _kinteach(args: list[str]) -> tuple[int, str, str]:
    import os
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "kinteach", *args],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "CI": "1"},
    )
    return r.returncode, r.stdout, r.stderr


def test_a_truncated_log_is_used_only_with_a_warning(seeds, tmp_path: Path) -> None:
    """A log cut in half (a killed writer): ``inspect --json`` says truncated; ``refine`` and
    ``learn`` use its complete samples with exit 0, one warning line on stderr naming it, and
    ``"truncated": true`` in their JSON (refine gave exit 0 and no warning before)."""
    import json

    log = _seed_log(tmp_path / "cut.mcap", 3000)
    raw = log.read_bytes()
    log.write_bytes(raw[: len(raw) // 2])
    code, out, err = _kinteach(["inspect", str(log), "--json"])
    assert code == 0, err
    doc = json.loads(out)
    assert doc["truncated"] is True and doc["status"] == "truncated"
    for args in (
        ["refine", str(seeds["primitive"]), str(log), "--eta", "0.5"],
        ["learn", str(log), "--states", "2"],
    ):
        p = tmp_path / f"{args[0]}.json"
        code, out, err = _kinteach([*args, "-o", str(p), "--json"])
        # refine may add its own fit warnings (this seed log lasts far longer than the primitive)
        warn = [ln for ln in err.splitlines() if "warning" in ln and "truncated" in ln]
        assert code == 0 and len(warn) == 1 and str(log) in warn[0], err
        assert "truncated" in warn[0] and json.loads(out)["truncated"] is True
        assert p.exists()
    rb.record(
        "run logs",
        "truncated log",
        "inspect, refine, learn",
        "exit 0, one warning line, truncated: true in the JSON",
    )


def test_an_intact_log_gives_no_warning(seeds, tmp_path: Path) -> None:
    """The same log uncut: refine says nothing of truncation on stderr (only that the log
    lasts longer than the primitive) and its summary has truncated false."""
    import json

    log = _seed_log(tmp_path / "whole.mcap", 3000)
    p = tmp_path / "r.json"
    code, out, err = _kinteach(
        ["refine", str(seeds["primitive"]), str(log), "--eta", "0.5", "-o", str(p), "--json"]
    )
    assert code == 0 and "truncated" not in err, err
    assert json.loads(out)["truncated"] is False
