"""The log process of a ``BackgroundRunLogWriter``: ring records -> MCAP file.

``python -m kinteach.record.logproc FILE_FD RING_FD BELL_IN BELL_OUT TMP PATH FORCE``
(started by :mod:`kinteach.record.background`, never by hand). It replays the ring's records
(:mod:`kinteach.record.wire`) on a synchronous ``RunLogWriter`` writing to the temp file
``TMP`` (open as ``FILE_FD``), and at CLOSE fsyncs it and commits it to ``PATH`` with
``fileio.commit_temp`` (a link that fails when a file appeared meanwhile, unless FORCE is 1);
at ABORT it deletes the temp file. If the producer goes away without CLOSE (its doorbell pipe
reaches end of file: it was killed), it deletes the temp file and exits, so nothing is written
after its parent is gone. If SIGTERM arrives while the producer lives (then after
``TERM_GRACE_S`` for a CLOSE to come), it writes what it received, closes the log with status
"interrupted" and commits it.
SIGINT is ignored: Ctrl-C is the producer's to handle. The outcome goes into the ring's status
area (DONE, or FAILED with a kind and a message) before the process exits.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from typing import TYPE_CHECKING, BinaryIO

from kinteach.errors import InputError
from kinteach.fileio import commit_temp
from kinteach.record.ring import DONE, FAIL_BUG, FAIL_INPUT, FAIL_OS, FAILED, Ring
from kinteach.record.wire import Replayer

if TYPE_CHECKING:
    from kinteach.record.writer import RunLogWriter

TERM_GRACE_S = 0.5  # after SIGTERM, how long a CLOSE from the producer is waited for
IDLE_WAIT_S = 0.2  # longest sleep between two looks at the ring


def make_writer(out: BinaryIO, init: dict) -> RunLogWriter:
    """The synchronous ``RunLogWriter`` of an INIT record, writing to the stream ``out``."""
    from kinteach.record.writer import RunLogWriter

    return RunLogWriter(
        out,
        metadata=init["metadata"],
        urdf_text=init["urdf_text"],
        urdf_name=init["urdf_name"],
    )


def finish_file(out, tmp: str, path: str, force: bool) -> None:
    """Flush, fsync and close ``out`` (the temp file ``tmp``), then move it to ``path``."""
    out.flush()
    os.fsync(out.fileno())
    out.close()
    commit_temp(tmp, path, force=force)


def run(
    file_fd: int, ring_fd: int, bell_in: int, bell_out: int, tmp: str, path: str, force: bool
) -> int:
    """The process body; returns its exit code (0: DONE)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    term_at: list[float] = []
    signal.signal(signal.SIGTERM, lambda *_: term_at.append(time.monotonic()))
    ring = Ring(ring_fd, bell_out, bell_in)
    os.close(ring_fd)
    out = os.fdopen(file_fd, "wb")

    replay = Replayer(lambda init: make_writer(out, init))
    outcome: str | None = None
    try:
        while outcome is None:
            data = ring.take()
            if data:
                outcome = replay.feed(data)
                continue
            if ring.peer_gone:  # the producer was killed: nothing more is written
                outcome = "<gone>"
                break
            if term_at and time.monotonic() - term_at[0] > TERM_GRACE_S:
                data = ring.take()  # anything committed just before the grace ran out
                if data:
                    outcome = replay.feed(data)
                if outcome is None:
                    outcome = "<gone>"
                break
            ring.wait(IDLE_WAIT_S)
        gone = outcome == "<gone>" and (ring.peer_gone or replay.writer is None)
        if outcome == "<abort>" or gone:  # aborted, or the producer was killed: no output
            out.close()
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        else:
            if outcome == "<gone>" and replay.writer is not None:  # not None: see `gone`
                replay.writer.close("interrupted")
            finish_file(out, tmp, path, force)
        ring.set_state(DONE)
        ring.ring()
        return 0
    except BaseException as e:
        with contextlib.suppress(OSError):
            out.close()
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, InputError):
            ring.set_state(FAILED, FAIL_INPUT, str(e))
        elif isinstance(e, OSError):
            ring.set_state(FAILED, FAIL_OS, e.strerror or str(e))
        else:
            ring.set_state(FAILED, FAIL_BUG, f"{type(e).__name__}: {e}")
        ring.ring()
        return 1
    finally:
        ring.close()


def main(argv: list[str]) -> int:
    file_fd, ring_fd, bell_in, bell_out = (int(a) for a in argv[:4])
    tmp, path, force = argv[4], argv[5], argv[6] == "1"
    import mcap.writer  # noqa: F401 - imported before the first record, not while replaying

    return run(file_fd, ring_fd, bell_in, bell_out, tmp, path, force)


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stderr.flush()
    os._exit(code)  # the file is in place and reported: skip the interpreter's teardown
