"""The producer side of a ``BackgroundRunLogWriter``: records into the ring, the log process's life.

Records (:mod:`kinteach.record.wire`) are appended to a buffer that goes into the shared-memory
ring (:mod:`kinteach.record.ring`) every ``FLUSH_BYTES``; the first ``START_BYTES`` are kept
here, so a short log never starts a log process (``close`` replays it in this process). Each
distinct call shape is sent once as a DEFINE record and then named by its structure id.
``close`` sends the summary and status and waits for the log process; ``abort`` makes it delete
the temp file. The topic methods that pack the calls are in ``record.background``.
"""

from __future__ import annotations

import contextlib
import os
import struct
import subprocess
import weakref
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from kinteach.errors import InputError
from kinteach.fileio import check_output_path, make_temp
from kinteach.record import wire
from kinteach.record.format import STATUSES
from kinteach.record.jsontext import dumps
from kinteach.record.process import (
    JOIN_TIMEOUT_S,
    ForkedProcess,
    cleanup,
    drop_temp,
    start_log_process,
)
from kinteach.record.ring import (
    DONE,
    FAIL_INPUT,
    FAIL_OS,
    FAILED,
    Ring,
    RingState,
    create_backing,
)

FLUSH_BYTES = 16 << 10  # records buffered here before they go into the ring (what the log
# process still has to replay when the run closes)
START_BYTES = 64 << 10  # records buffered before the log process starts (a few tenths of a
# second of an LWR log at 100 Hz, so the process's start overlaps the run): a log that closes
# smaller is replayed here at close, without a process
MAX_STRUCTURES = 4096  # distinct call shapes given an id; beyond, calls go as ready JSON
PACK_ERRORS = (TypeError, ValueError, BufferError, OverflowError)
_frec = wire.float_record


class RecordProducer:
    """Buffer, structure ids and log process of a background writer (a mixin placed before
    ``RunLogWriter``: its ``_write_json``, ``close`` and ``abort`` replace the synchronous ones)."""

    closed: bool
    _summary: Mapping[str, Any] | None
    _end_ns: int
    _sids: dict[Any, int]
    _buf: bytearray
    _kernels: Any
    _pack: Any
    _path: Path
    _tmp: str
    _fd: int
    _force: bool
    _proc: subprocess.Popen | ForkedProcess | None
    _ring: Ring | None
    _flush_at: int
    _finalizer: weakref.finalize

    def _init_producer(self, target: str | os.PathLike, force: bool, init: bytes) -> None:
        """Producer state: the temp file beside ``target`` (checked), no log process yet, and
        the buffer holding the INIT record ``init`` (metadata, URDF)."""
        self.closed = False
        self._summary = None
        self._end_ns = 0
        self._sids = {}
        self._buf = bytearray()
        from kinteach import native

        k = native.kernels()
        self._kernels = k
        self._pack = None if k is None else k.pack_floats  # None: struct packs lists of floats
        self._path = p = check_output_path(target, force=force)
        fd, self._tmp = make_temp(p)
        self._fd = fd  # the temp file, until the log process (or close) takes it
        self._force = force
        self._proc = None
        self._ring = None
        self._flush_at = START_BYTES  # FLUSH_BYTES once the log process runs
        self._finalizer = weakref.finalize(self, drop_temp, fd, self._tmp)
        self._buf += wire.record(wire.INIT, init)

    def _start_process(self) -> None:
        """Start the log process on the temp file and a fresh ring (once)."""
        if self._proc is not None:
            return
        try:
            backing = create_backing()
        except OSError as e:  # ``ulimit -f``, a full /dev/shm: no output, the temp file goes
            self.abort()
            raise InputError(
                f"cannot write: the run log's buffer: {e.strerror or e}", path=self._path
            ) from None
        child_fds: list[int] = [self._fd, backing]
        try:
            p2c_r, p2c_w = os.pipe()
            child_fds.append(p2c_r)
            c2p_r, c2p_w = os.pipe()
            child_fds.append(c2p_w)
            self._ring = Ring(child_fds[1], p2c_w, c2p_r)
            self._finalizer.detach()
            self._finalizer = weakref.finalize(self, cleanup, self._ring, None)
            self._proc = start_log_process(child_fds, self._tmp, self._path, self._force)
            self._fd = -1  # the log process has the temp file now
            self._finalizer.detach()
            self._finalizer = weakref.finalize(self, cleanup, self._ring, self._proc)
        finally:
            started = self._proc is not None
            if not started:  # cut short (a signal): keep the temp file here, close replays it
                self._finalizer.detach()
                if self._ring is not None:
                    with contextlib.suppress(Exception):
                        self._ring.close()
                    self._ring = None
                self._finalizer = weakref.finalize(self, drop_temp, self._fd, self._tmp)
            for f in child_fds[0 if started else 1 :]:  # the log process has its copies
                with contextlib.suppress(OSError):
                    os.close(f)
        self._flush_at = FLUSH_BYTES

    def _alive(self) -> None:
        """Raise if the log process has ended (called while waiting for ring space)."""
        if self._proc is not None and self._proc.poll() is not None:
            self._raise_failure()
            raise RuntimeError(f"run-log process ended early (exit {self._proc.returncode})")

    def _flush(self) -> None:
        data = self._buf
        if not data:
            return
        if self._proc is None:
            if len(data) < START_BYTES and not self.closed:
                return  # a short log may never need the log process (see close)
            self._start_process()
        self._buf = bytearray()
        ring = self._ring
        assert ring is not None  # the log process runs: its ring exists
        head0 = ring.head
        try:
            ring.publish(data, self._alive)
        except BaseException:  # keep what was not committed, in order (Ctrl-C while waiting)
            self._buf = data[ring.head - head0 :] + self._buf
            raise

    def _sid(self, key: tuple) -> int | None:
        """The structure id of ``key`` (sent on first use), None past ``MAX_STRUCTURES``."""
        sid = self._sids.get(key)
        if sid is None:
            if len(self._sids) >= MAX_STRUCTURES:
                return None
            sid = self._sids[key] = wire.FIRST_STRUCTURE + len(self._sids)
            self._buf += wire.record(wire.DEFINE, wire.SID.pack(sid) + wire.key_json(key))
        return sid

    def _put(self, key: tuple, vals: list[float]) -> bool:
        """Append one float record (``vals`` = [t, ...]); False if ``key`` got no id or a
        value is not a number (then the caller takes the synchronous path)."""
        if self.closed:
            raise ValueError("run log is closed")
        sid = self._sid(key)
        if sid is None:
            return False
        return self._put_sid(sid, vals)

    def _put_parts(self, sid: int, parts: tuple) -> bool:
        """Append one float record of ``parts`` (``kinteach.native.pack_floats``: numbers,
        lists and 1-D float64 arrays, no list built here); False if a value is not a number."""
        try:
            self._pack(self._buf, sid, parts)
        except PACK_ERRORS:
            return False
        if len(self._buf) >= self._flush_at:
            self._flush()
        return True

    def _put_sid(self, sid: int, vals: list[float]) -> bool:
        n = len(vals)
        try:
            rec = _frec(n).pack(sid, 8 * n, *vals)
        except (struct.error, TypeError, OverflowError):
            return False
        self._buf += rec
        if len(self._buf) >= self._flush_at:
            self._flush()
        return True

    def _write_json(self, topic: str, ns: int, data: bytes) -> None:
        """A message formatted here (``RunLogWriter``'s code), sent as ready JSON."""
        if self.closed:
            raise ValueError("run log is closed")
        tb = topic.encode("utf-8")
        head = wire.RAW_HEAD.pack(ns, len(tb))
        self._buf += wire.HDR.pack(wire.RAW, len(head) + len(tb) + len(data)) + head + tb + data
        if len(self._buf) >= self._flush_at:
            self._flush()

    def _put_flat(self, sid: int, t: float, vals: list[float]) -> bool:
        """One float record ``[t, *vals]``; False if a value is not a number."""
        if self._pack is not None:
            return self._put_parts(sid, (float(t), vals))
        return self._put_sid(sid, [float(t), *vals])

    # ---- end ----------------------------------------------------------------------------------
    def close(self, status: str = "ok") -> None:
        """Send the summary and status, wait for the log process to finish and move the file
        into place. Idempotent. Raises InputError if it could not write the file."""
        if self.closed:
            return
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        try:
            if self._summary is not None:
                self._buf += wire.record(wire.SUMMARY, dumps(self._summary))
        except BaseException:
            self.abort()
            raise
        self.closed = True
        self._buf += wire.record(wire.CLOSE, status.encode("ascii"))
        self._finish()

    def abort(self, error: BaseException | None = None) -> None:
        """Drop the output: the log process deletes the temp file; nothing is left at the path."""
        if self.closed:
            return
        self.closed = True
        self._buf = bytearray(wire.record(wire.ABORT, b"") if self._proc is not None else b"")
        try:
            if self._proc is not None:
                self._finish(timeout=JOIN_TIMEOUT_S)
        except Exception:
            pass
        finally:
            self._finalizer.detach()
            with contextlib.suppress(OSError):
                if self._fd >= 0:
                    os.close(self._fd)
            with contextlib.suppress(OSError):
                os.unlink(self._tmp)

    def _finish(self, timeout: float | None = None) -> None:
        if self._proc is None:  # a short log: replay it here, as the log process would
            self._finish_here()
            return
        proc = self._proc
        try:
            if proc.poll() is None:
                self._flush()
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        finally:
            self._finalizer.detach()
            ring = self._ring
            assert ring is not None  # the log process ran: its ring exists
            state = ring.state()
            ring.close()
        if state.state != DONE:
            with contextlib.suppress(OSError):
                os.unlink(self._tmp)
            self._raise_failure(state)
            raise RuntimeError(f"run-log process ended without finishing (exit {proc.returncode})")

    def _finish_here(self) -> None:
        """Replay the buffered records on a synchronous writer in this process."""
        from kinteach.record.logproc import finish_file, make_writer

        self._finalizer.detach()
        out = os.fdopen(self._fd, "wb")
        self._fd = -1
        try:
            replay = wire.Replayer(lambda init: make_writer(out, init))
            data, self._buf = self._buf, bytearray()
            replay.feed(bytes(data))
            finish_file(out, self._tmp, str(self._path), self._force)
        except OSError as e:
            raise InputError(f"cannot write: {e.strerror or e}", path=self._path) from e
        finally:
            with contextlib.suppress(OSError):
                out.close()
            with contextlib.suppress(OSError):
                os.unlink(self._tmp)  # gone already after a successful replace

    def _raise_failure(self, state: RingState | None = None) -> None:
        if state is None:
            if self._ring is None:
                return
            state = self._ring.state()
        code, kind, message = state
        if code != FAILED:
            return
        if kind == FAIL_OS:
            raise InputError(f"cannot write: {message}", path=self._path)
        if kind == FAIL_INPUT:
            raise InputError(message)  # it names the file already
        raise RuntimeError(f"run-log process failed: {message}")
