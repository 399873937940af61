"""Outputs under hostile conditions through the CLI (issue 13, items 1, 2, 5 and 7): special
files at the target, a file-size limit, SIGKILL leftovers and the log process after a kill.
Each case runs a real ``python -m kinteach`` process."""

from __future__ import annotations

import os
import resource
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rb_helpers as rb

ENV = {**os.environ, "CI": "1"}
KINTEACH = [sys.executable, "-m", "kinteach"]
LATE_WRITE_S = 0.5  # how long after a kill the folder is watched for a late file


def _kinteach(args: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        KINTEACH + args, env=ENV, capture_output=True, text=True, timeout=300, **kw
    )


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def _special(tmp_path: Path, kind: str) -> Path:
    p = tmp_path / "target.json"
    if kind == "FIFO":
        os.mkfifo(p)
    elif kind == "device node":
        try:
            os.mknod(p, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        except PermissionError:
            pytest.skip("mknod not permitted here")
    else:  # like /dev/stdout: a symlink to a device
        p.symlink_to("/dev/null")
    return p


@pytest.mark.parametrize("kind", ["FIFO", "device node", "symlink to a device"])
@pytest.mark.parametrize("force", [False, True], ids=["no-force", "force"])
def test_special_file_target_is_refused(seeds, tmp_path: Path, kind: str, force: bool) -> None:
    """``learn -o`` onto a FIFO, a character device (mknod in a temp folder) or a symlink to
    one: exit 2, one line naming it, the special file untouched and no temp file, with and
    without --force (the FIFO needs no reader: nothing blocks)."""
    p = _special(tmp_path, kind)
    before = os.lstat(p)
    r = _kinteach(
        ["learn", str(seeds["csv"]), "--states", "2", "-o", str(p)] + (["--force"] if force else [])
    )
    line = _one_line(r.stderr)
    assert r.returncode == 2 and str(p) in line and "not a regular file" in line, r.stderr
    after = os.lstat(p)
    assert (after.st_mode, after.st_ino, after.st_rdev) == (
        before.st_mode,
        before.st_ino,
        before.st_rdev,
    )
    assert [x.name for x in tmp_path.iterdir()] == [p.name]
    rb.record(
        "outputs",
        f"learn -o {kind}",
        "--force" if force else "no --force",
        "exit 2, one line, the special file untouched",
    )


def _fsize(limit: int):
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


@pytest.mark.slow
def test_file_size_limit_during_run(seeds, tmp_path: Path) -> None:
    """``ulimit -f`` (600 kB) below the log process's shared-memory buffer: exit 2 with one
    line, no log and no temp file (it was a traceback, 'negative file descriptor', and a
    temp file stayed)."""
    out = tmp_path / "r.mcap"
    r = _kinteach(
        rb.position_run(seeds["primitive"], "5", out),
        preexec_fn=_fsize(600 << 10),
        cwd=tmp_path,
    )
    line = _one_line(r.stderr)
    assert r.returncode == 2 and "cannot write" in line, r.stderr
    assert list(tmp_path.iterdir()) == []
    rb.record(
        "outputs",
        "run under ulimit -f 600 kB",
        "buffer above the limit",
        "exit 2, one line, no log, no temp",
    )


@pytest.mark.slow
@pytest.mark.parametrize("after_s", [0.0, 3.0], ids=["before the log process", "during it"])
def test_sigkill_leaves_no_late_file_and_its_temp_is_cleaned(
    seeds, tmp_path: Path, after_s: float
) -> None:
    """SIGKILL of a ``run`` as soon as its temp file appears (before the log process starts:
    the hidden 0-byte file that used to stay) or once its log process works: no ``r.mcap``
    appears afterwards (the log process writes nothing once its parent is gone); the
    pid-named temp file that remains is removed by the next run to the same target."""
    out = tmp_path / "r.mcap"
    args = rb.position_run(seeds["primitive"], "600", out)
    proc = subprocess.Popen(KINTEACH + args, env=ENV, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(tmp_path.glob(".r.mcap.kt*.tmp")):
        time.sleep(0.02)
    time.sleep(after_s)  # 3 s: past START_BYTES, the log process runs
    proc.send_signal(signal.SIGKILL)
    proc.wait(60)
    time.sleep(LATE_WRITE_S)
    assert not out.exists(), "a log appeared after its writer was killed"
    leftovers = sorted(p.name for p in tmp_path.iterdir())
    assert all(n.startswith(f".r.mcap.kt{proc.pid}-") for n in leftovers), leftovers
    if after_s == 0.0:  # the parent's own temp file, which no code of it could remove
        assert leftovers, "expected the killed run's temp file"
    r = _kinteach([*args[:-4], "--duration", "0.1", "-o", str(out)])
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]
    rb.record(
        "outputs",
        "SIGKILL during run",
        "then a second run",
        f"no late log; {len(leftovers)} temp file(s) cleaned by the next run",
    )


@pytest.mark.parametrize("command", ["inspect", "learn", "show", "refine"])
def test_a_fifo_input_does_not_hang(seeds, tmp_path: Path, command: str) -> None:
    """An input that is a FIFO with no writer (opening it would block forever): exit 2 with
    one line naming it, promptly."""
    suffix = {"inspect": ".mcap", "learn": ".csv", "show": ".json", "refine": ".mcap"}[command]
    fifo = tmp_path / f"in{suffix}"
    os.mkfifo(fifo)
    args = {
        "inspect": ["inspect", str(fifo)],
        "learn": ["learn", str(fifo), "--states", "2", "-o", str(tmp_path / "p.json")],
        "show": ["show", str(fifo)],
        "refine": [
            "refine",
            str(seeds["primitive"]),
            str(fifo),
            "--eta",
            "0.5",
            "-o",
            str(tmp_path / "r.json"),
        ],
    }[command]
    r = subprocess.run(KINTEACH + args, env=ENV, capture_output=True, text=True, timeout=60)
    line = _one_line(r.stderr)
    assert r.returncode == 2 and str(fifo) in line, r.stderr
    rb.record("inputs", f"{command} of a FIFO", "no writer", "exit 2, one line, no hang")
