"""A single-producer, single-consumer byte ring in shared memory, with pipe doorbells.

The run loop (producer) appends bytes; the log process (consumer) takes them. Layout of the
shared mapping: a ``HEADER`` of counters and a status area, then ``capacity`` ring bytes::

    int64 head      total bytes published by the producer (written by it only)
    int64 tail      total bytes taken by the consumer (written by it only)
    int32 state     consumer state: RUNNING, DONE, FAILED
    int32 kind      failure kind (FAIL_OS, FAIL_INPUT, FAIL_BUG)
    int32 length    length of the failure message (UTF-8, from MESSAGE_AT)

Publishing writes the bytes at ``head % capacity`` and then stores the new ``head``: that one
aligned 8-byte store is the commit, so a producer interrupted anywhere (Ctrl-C) can tell from
``head`` alone what was published (nothing is lost or sent twice). The order "data, then
counter" needs a CPU that keeps stores in order and loads in order (x86-64's TSO): ``usable()``
says whether this machine is one; elsewhere kinteach writes logs synchronously.

Doorbells: one byte on a non-blocking pipe after each commit (producer -> consumer) and after
each take (consumer -> producer), so neither side spins; a full doorbell pipe is ignored (the
other side reads the counters anyway). End of file on a doorbell means the other process is
gone: the consumer then finishes the log, the producer raises.
"""

from __future__ import annotations

import contextlib
import mmap
import os
import platform
import select
from typing import NamedTuple

import numpy as np

HEADER = 4096  # bytes before the ring
MESSAGE_AT = 64  # offset of the failure message in the header
CAPACITY = 4 << 20  # ring bytes: ~0.5 s of a justin19 log at 100 Hz (absorbs the child's start)
RUNNING, DONE, FAILED = 0, 1, 2
FAIL_OS, FAIL_INPUT, FAIL_BUG = 1, 2, 3
_TSO_MACHINES = ("x86_64", "amd64", "i386", "i686", "x86")


class RingState(NamedTuple):
    """The consumer's state as the status area holds it."""

    state: int  # RUNNING, DONE or FAILED
    kind: int  # FAIL_OS, FAIL_INPUT or FAIL_BUG when FAILED, else 0
    message: str  # the failure's message (UTF-8), "" when none


def usable() -> bool:
    """Whether the ring's memory-ordering assumption holds here (x86, POSIX)."""
    return os.name == "posix" and platform.machine().lower() in _TSO_MACHINES


def create_backing(capacity: int = CAPACITY) -> int:
    """A file descriptor of ``HEADER + capacity`` zeroed bytes of anonymous shared memory."""
    size = HEADER + capacity
    if hasattr(os, "memfd_create"):
        fd = os.memfd_create("kinteach-runlog", 0)
    else:  # pragma: no cover - macOS & co: an unlinked temporary file
        import tempfile

        with tempfile.TemporaryFile() as f:
            fd = os.dup(f.fileno())
    os.ftruncate(fd, size)
    return fd


class Ring:
    """One side of the ring over the backing ``fd`` (mapped here; the fd may be closed after).

    ``bell_out``: write end of the doorbell to the other side; ``bell_in``: read end of the
    other side's doorbell (both raw file descriptors, owned by this object).
    """

    def __init__(self, fd: int, bell_out: int, bell_in: int) -> None:
        size = os.fstat(fd).st_size
        self.capacity = size - HEADER
        self._mm = mmap.mmap(fd, size)
        self._ctr = np.frombuffer(self._mm, dtype=np.int64, count=2)  # head, tail
        self._st = np.frombuffer(self._mm, dtype=np.int32, count=3, offset=16)
        self._view = memoryview(self._mm)[HEADER:]
        self.bell_out, self.bell_in = bell_out, bell_in
        os.set_blocking(bell_out, False)
        self.peer_gone = False

    # ---- counters ------------------------------------------------------------------------
    @property
    def head(self) -> int:
        return int(self._ctr[0])

    @property
    def tail(self) -> int:
        return int(self._ctr[1])

    # ---- producer --------------------------------------------------------------------------
    def publish(self, data: bytes | bytearray, alive=None) -> None:
        """Append ``data`` (committed in pieces of at most half the ring), waiting for space
        while the consumer lags (back-pressure). ``alive()`` is called while waiting and may
        raise (a dead consumer)."""
        cap = self.capacity
        n, done = len(data), 0
        mv = memoryview(data)
        while done < n:
            piece = min(n - done, cap // 2)
            head = self.head
            while head + piece - self.tail > cap:
                if alive is not None:
                    alive()
                self.wait(0.05)
            pos = head % cap
            first = min(piece, cap - pos)
            self._view[pos : pos + first] = mv[done : done + first]
            if first < piece:
                self._view[: piece - first] = mv[done + first : done + piece]
            self._ctr[0] = head + piece  # the commit
            done += piece
            self.ring()

    # ---- consumer --------------------------------------------------------------------------
    def take(self) -> bytes:
        """All published bytes not taken yet (b"" if none); frees their space."""
        head, tail = self.head, self.tail
        if head == tail:
            return b""
        cap = self.capacity
        pos = tail % cap
        n = head - tail
        first = min(n, cap - pos)
        out = bytes(self._view[pos : pos + first])
        if first < n:
            out += bytes(self._view[: n - first])
        self._ctr[1] = head
        self.ring()
        return out

    # ---- status area ------------------------------------------------------------------------
    def set_state(self, state: int, kind: int = 0, message: str = "") -> None:
        raw = message.encode("utf-8", "replace")[: HEADER - MESSAGE_AT]
        self._mm[MESSAGE_AT : MESSAGE_AT + len(raw)] = raw
        self._st[1], self._st[2] = kind, len(raw)
        self._st[0] = state

    def state(self) -> RingState:
        """The consumer's state, failure kind and message."""
        n = int(self._st[2])
        message = self._mm[MESSAGE_AT : MESSAGE_AT + n].decode()
        return RingState(int(self._st[0]), int(self._st[1]), message)

    # ---- doorbells ----------------------------------------------------------------------------
    def ring(self) -> None:
        """Wake the other side (a full doorbell pipe means it has not looked yet: fine)."""
        with contextlib.suppress(BlockingIOError, BrokenPipeError):
            os.write(self.bell_out, b"\0")

    def wait(self, timeout: float) -> None:
        """Sleep until the other side rings or ``timeout`` [s]; sets ``peer_gone`` on EOF."""
        if self.peer_gone:
            return
        r, _, _ = select.select([self.bell_in], [], [], timeout)
        if r and not os.read(self.bell_in, 65536):
            self.peer_gone = True

    def close(self) -> None:
        """Unmap and close the doorbells (idempotent)."""
        for fd in (self.bell_out, self.bell_in):
            with contextlib.suppress(OSError):
                os.close(fd)
        self.bell_out = self.bell_in = -1
        if not self._mm.closed:
            del self._ctr, self._st
            self._view.release()
            self._mm.close()
