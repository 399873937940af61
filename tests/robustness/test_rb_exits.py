"""Exit codes under hostile conditions (issue 13, items 5 and 6): an unwritable stdout, bad
``--duration`` values, and SIGINT/SIGTERM at start-up and at close (mid-run: test_rb_faults).

The README's promise: 0 ok, 2 bad input (one line), 130 Ctrl-C, 143 SIGTERM, 1 only a bug.
Every case runs a real ``python -m kinteach`` process.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rb_helpers as rb

ENV = {**os.environ, "CI": "1"}
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}
KINTEACH = [sys.executable, "-m", "kinteach"]
START_DELAYS_S = (0.02, 0.06, 0.12, 0.2)  # inside the interpreter's and kinteach's imports


def _close_stdout() -> None:
    os.close(1)


def _stdout_case(args: list[str], how: str, cwd: Path) -> tuple[int, str]:
    """Run with stdout closed (``>&-``), full (``> /dev/full``) or a pipe read for 100 bytes
    and closed (``| head -c 100``)."""
    if how == "closed":
        p = subprocess.run(
            KINTEACH + args,
            cwd=cwd,
            env=ENV,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=_close_stdout,
            timeout=300,
        )
        return p.returncode, p.stderr
    if how == "full":
        with open("/dev/full", "wb") as full:
            p = subprocess.run(
                KINTEACH + args,
                cwd=cwd,
                env=ENV,
                stdout=full,
                stderr=subprocess.PIPE,
                text=True,
                timeout=300,
            )
        return p.returncode, p.stderr
    proc = subprocess.Popen(
        KINTEACH + args, cwd=cwd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.read(100)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    return proc.wait(timeout=300), err


STDOUT_CASES = [
    ("show --json", "closed"),
    ("show --json", "full"),
    ("generate -o -", "closed"),
    ("generate -o -", "full"),
    ("run -o -", "closed"),
    ("run -o -", "full"),
    ("run -o -", "head"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("command", "how"), STDOUT_CASES)
def test_unwritable_stdout_is_exit_2_one_line(
    seeds, tmp_path: Path, command: str, how: str
) -> None:
    """stdout closed, full or a pipe closed early: exit 2 and one stderr line saying stdout
    cannot be written (it was a traceback, exit 1)."""
    prim = str(seeds["primitive"])
    args = {
        "show --json": ["show", prim, "--json"],
        "generate -o -": ["generate", prim, "--dt", "0.0001", "-o", "-"],
        "run -o -": rb.position_run(prim, "3", "-"),
    }[command]
    code, err = _stdout_case(args, how, tmp_path)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "cannot write to stdout" in lines[0], (code, err)
    assert list(tmp_path.iterdir()) == []
    rb.record("exit codes", f"{command}", f"stdout {how}", "exit 2, one line")


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0", "1e-9", "0.0005", "1e300"])
def test_bad_duration_is_exit_2(seeds, tmp_path: Path, value: str) -> None:
    """``--duration`` must be finite and at least one step (1 ms): NaN, inf, <= 0 and less
    than a step are exit 2 with one line naming --duration (NaN was a traceback, 1e-9 ran 0
    steps and said ok)."""
    out = tmp_path / "r.mcap"
    p = subprocess.run(
        KINTEACH + rb.position_run(seeds["primitive"], value, out),
        env=ENV,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "--duration" in lines[0], p.stderr
    assert not out.exists()
    rb.record("exit codes", "run --duration", value, "exit 2, one line")


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
@pytest.mark.parametrize("delay", START_DELAYS_S)
def test_signal_at_start_up(seeds, tmp_path: Path, sig: int, delay: float) -> None:
    """A signal while the interpreter and kinteach import: exit 130 (SIGINT) or 143 (SIGTERM),
    no traceback, no output. Before kinteach's first line runs the signal's default action
    applies (killed by SIGTERM, which shells report as 143, -15 here); a SIGINT inside
    CPython's own site import is CPython's fatal error (exit 1), recorded as such."""
    out = tmp_path / "p.json"
    proc = subprocess.Popen(
        KINTEACH + ["learn", str(seeds["csv"]), "--states", "2", "-o", str(out)],
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    if proc.poll() is not None:  # the command beat the signal: then it finished cleanly
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 0 and out.exists(), err
        return
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 1 and "init_import_site" in err and sig == signal.SIGINT:
        # CPython's own start-up (site import, before any kinteach code): its fatal error is
        # not kinteach's to change (docs/limits.md)
        rb.record(
            "exit codes",
            "SIGINT at start-up",
            f"after {delay} s, in CPython's init",
            "exit 1 by CPython (before kinteach runs)",
        )
        return
    if proc.returncode == 0:  # a loaded machine got past the work: the signal came at close
        from kinteach.primitive import load_primitive

        load_primitive(out)
        return
    assert proc.returncode in (EXIT[sig], -sig), (proc.returncode, err)
    assert "Traceback" not in err, err
    assert not out.exists() and list(tmp_path.iterdir()) == []
    code = proc.returncode
    how = f"exit {code}" if code >= 0 else f"killed by the signal (shells: exit {128 - code})"
    rb.record(
        "exit codes",
        f"{signal.Signals(sig).name} at start-up",
        f"after {delay} s",
        f"{how}, no output",
    )


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_signal_at_close(seeds, tmp_path: Path, sig: int) -> None:
    """A signal the moment the run log appears (the command is closing): exit 0 (the outcome
    was decided) or 130/143; never a traceback or a temp file, and the log, when there, is
    complete and readable."""
    from kinteach.record import RunLog

    out = tmp_path / "r.mcap"
    proc = subprocess.Popen(
        KINTEACH + [*rb.position_run(seeds["primitive"], "1", out), "--json"],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not out.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.001)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (0, EXIT[sig]), (proc.returncode, err)
    assert "Traceback" not in err, err
    assert [p.name for p in tmp_path.iterdir()] == ["r.mcap"]
    assert RunLog.open(out).status in ("ok", "interrupted")
    rb.record(
        "exit codes",
        f"{signal.Signals(sig).name} at close",
        "as the log appears",
        f"exit {proc.returncode}, log complete",
    )
