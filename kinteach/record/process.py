"""The log process of a background run-log writer: started, waited for, killed, cleaned up.

On Linux the log process is a fork of this one (``ForkedProcess`` gives it the part of
``subprocess.Popen``'s API the writer uses); ``KINTEACH_LOG_PROCESS=spawn`` (and other systems)
start a new interpreter running ``python -m kinteach.record.logproc``. Either way it runs in its
own session with only its four descriptors (temp file, ring, doorbell in, doorbell out).
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

from kinteach.record.ring import Ring

JOIN_TIMEOUT_S = 30.0  # how long ``abort`` waits for the log process before killing it


def drop_temp(fd: int, tmp: str) -> None:
    """Finalizer before the log process started: nothing was written, remove the temp file."""
    with contextlib.suppress(OSError):
        os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def cleanup(ring: Ring, proc: subprocess.Popen | ForkedProcess | None) -> None:
    """Finalizer: closing the doorbell tells the log process to finish (status interrupted)."""
    ring.close()
    if proc is not None and proc.poll() is None:
        with contextlib.suppress(Exception):
            proc.wait(JOIN_TIMEOUT_S)


class ForkedProcess:
    """The ``subprocess.Popen`` calls the writer makes (pid, poll, wait, kill, returncode) for a
    child made by ``os.fork``."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is not None:
            return self.returncode
        if timeout is None:
            _pid, status = os.waitpid(self.pid, 0)
            self.returncode = os.waitstatus_to_exitcode(status)
            return self.returncode
        end = time.monotonic() + timeout
        pidfd = -1
        with contextlib.suppress(AttributeError, OSError):
            pidfd = os.pidfd_open(self.pid)  # readable once the child has exited (Linux 5.3+)
        try:
            delay = 1e-4
            while (code := self.poll()) is None:
                left = end - time.monotonic()
                if left <= 0:
                    raise subprocess.TimeoutExpired(f"log process {self.pid}", timeout)
                if pidfd >= 0:
                    select.select([pidfd], [], [], left)
                else:  # no pidfd: poll, backing off
                    time.sleep(min(delay, left))
                    delay = min(2 * delay, 0.01)
        finally:
            if pidfd >= 0:
                os.close(pidfd)
        return code

    def kill(self) -> None:
        if self.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)


def fork_log_process(fds: list[int], tmp: str, path: Path, force: bool) -> ForkedProcess:
    """The log process as a fork of this one (a new interpreter would first import what it
    needs, for a short run most of the log's wall time; docs/house.md). The child starts
    its own session, keeps only ``fds`` open (so other writers' doorbell pipes still see their
    producer go away), freezes the objects it inherited (no finalizer of this process runs in
    it), replays the ring and leaves by ``os._exit``."""
    import gc

    from kinteach.record import logproc

    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return ForkedProcess(pid)
    code = 1  # the child: nothing below may return into the parent's code
    try:
        gc.freeze()
        os.setsid()
        keep = sorted(fds)
        lo = 3
        for fd in keep:
            os.closerange(lo, fd)
            lo = fd + 1
        os.closerange(lo, 1 << 20)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        file_fd, ring_fd, bell_in, bell_out = fds
        code = logproc.run(file_fd, ring_fd, bell_in, bell_out, tmp, str(path), force)
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def start_log_process(
    fds: list[int], tmp: str, path: Path, force: bool
) -> subprocess.Popen | ForkedProcess:
    """Start the log process with ``fds`` = (output temp file, ring, doorbell in, doorbell out)
    in its own session (terminal signals reach this process only): a fork on Linux
    (``KINTEACH_LOG_PROCESS=spawn`` starts a new interpreter instead, as on other systems)."""
    # fork on Linux only: on macOS a forked child of a process that loaded system frameworks
    # (GL, Cocoa) may crash, so there the log process is a new interpreter
    forking = sys.platform.startswith("linux") and hasattr(os, "fork")
    if forking and os.environ.get("KINTEACH_LOG_PROCESS", "fork") != "spawn":
        return fork_log_process(fds, tmp, path, force)
    root = str(Path(__file__).resolve().parents[2])  # the folder holding the kinteach package
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    env["OPENBLAS_NUM_THREADS"] = "1"
    argv = [sys.executable, "-m", "kinteach.record.logproc", *map(str, fds), tmp, str(path)]
    return subprocess.Popen(
        [*argv, "1" if force else "0"],
        pass_fds=tuple(fds),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        start_new_session=True,
        env=env,
    )
