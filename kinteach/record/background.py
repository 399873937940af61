"""A run-log writer whose JSON formatting, compression and file writes run in a log process.

``BackgroundRunLogWriter`` has ``RunLogWriter``'s API (``RunLogWriter(path)`` returns one, see
``writer.background_wanted``). Its topic methods pack the call's floats into records
(:mod:`kinteach.record.wire`, ~1-3 us a call) and append them to a buffer that goes, every
``FLUSH_BYTES``, into a shared-memory ring (:mod:`kinteach.record.ring`). The log process
(:mod:`kinteach.record.logproc`) replays the records on a synchronous ``RunLogWriter``: the
file has the bytes the synchronous writer gives for the same calls (tests/record checks a real
run byte for byte). Calls the fast path does not know (``message``, ``transforms``, unusual
types) are formatted here, by ``RunLogWriter``'s own code, and sent as ready JSON.

Guarantees:
- errors of the arguments are raised by the call, as the synchronous writer raises them;
  an output that cannot be written is an ``InputError`` at construction (exists, no folder)
  or at ``close`` (disk full: the log process reports it);
- memory is flat: the ring is ``ring.CAPACITY`` bytes; when the log process lags, the loop
  waits for space (back-pressure);
- ``close(status)`` sends the summary and status, waits for the log process, which finishes
  the MCAP, fsyncs it and moves it into place (temp file beside the target, as
  ``fileio.atomic_output``); ``abort()`` makes it delete the temp file (no output);
- the log process is a fork of this one (~5 ms; ``KINTEACH_LOG_PROCESS=spawn`` starts a new
  interpreter instead, ~0.2 s of imports): it closes every inherited descriptor but its own four,
  freezes the inherited objects (none of this process's finalizers runs there) and leaves by
  ``os._exit``;
- the log process ignores Ctrl-C and SIGTERM sent to the terminal's process group (its own
  session): the loop catches them and closes the log with status "interrupted". If this
  process dies without closing (SIGKILL), the log process sees its doorbell pipe close, deletes
  the temp file and exits: nothing is written after this process is gone (a CI clean-up that
  follows the kill never races a late file). The temp file carries this process's pid, so
  should both die at once the next write to the same target removes it
  (``fileio.clean_stale_temps``).
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import struct
import subprocess
import sys
import time
import weakref
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.errors import InputError
from kinteach.fileio import check_output_path, make_temp
from kinteach.record import wire
from kinteach.record.ring import DONE, FAIL_INPUT, FAIL_OS, FAILED, Ring, create_backing
from kinteach.record.writer import (
    STATUSES,
    RunLogWriter,
    _floats,
    dumps,
    run_metadata,
    time_ns,
)

FLUSH_BYTES = 16 << 10  # records buffered here before they go into the ring (what the log
# process still has to replay when the run closes)
START_BYTES = 64 << 10  # records buffered before the log process starts (~0.4 s of an LWR
# log at 100 Hz, so its ~0.3 s start overlaps the run): a log that closes smaller is replayed
# here at close, without a process
MAX_STRUCTURES = 4096  # distinct call shapes given an id; beyond, calls go as ready JSON
JOIN_TIMEOUT_S = 30.0  # how long ``abort`` waits for the log process before killing it
_D = wire.doubles(1)
_frec = wire.float_record


def _extend(vals: list, x: Any) -> int:
    """Append the floats of ``x`` (a flat list, tuple or 1-D array) to ``vals``; their count.

    Lists and tuples go in as they are: ``struct`` turns each item into a float64 as
    ``float()`` would, or refuses it (the caller then takes the synchronous path)."""
    tx = type(x)
    if tx is list or tx is tuple:
        vals += x
        return len(x)
    if tx is np.ndarray and x.ndim == 1:
        vals += x.tolist()
        return x.shape[0]
    f = _floats(x)
    vals += f
    return len(f)


def _n1(x: Any) -> int:
    """The value count of ``x`` when ``pack_floats`` takes it as it is (a list or tuple, or a
    1-D C-contiguous float64 array), else -1 (then ``_extend``'s path)."""
    tx = type(x)
    if tx is list or tx is tuple:
        return len(x)
    if tx is np.ndarray and x.ndim == 1 and x.dtype == _F64 and x.flags.c_contiguous:
        return x.shape[0]
    return -1


_F64 = np.dtype(np.float64)
_PACK_ERRORS = (TypeError, ValueError, BufferError, OverflowError)


def _strs(*xs: Any) -> bool:
    return all(type(x) is str for x in xs)


def _drop(fd: int, tmp: str) -> None:
    """Finalizer before the log process started: nothing was written, remove the temp file."""
    with contextlib.suppress(OSError):
        os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _cleanup(ring: Ring, proc: subprocess.Popen | None) -> None:
    """Finalizer: closing the doorbell tells the log process to finish (status interrupted)."""
    ring.close()
    if proc is not None and proc.poll() is None:
        with contextlib.suppress(Exception):
            proc.wait(JOIN_TIMEOUT_S)


class _Forked:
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
            while self.poll() is None:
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
        return self.returncode

    def kill(self) -> None:
        if self.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)


def _fork(fds: list[int], tmp: str, path: Path, force: bool) -> _Forked:
    """The log process as a fork of this one (~2 ms; a new interpreter takes ~0.2 s to import
    what it needs, which for a short fast run was most of the log's wall time). The child starts
    its own session, keeps only ``fds`` open (so other writers' doorbell pipes still see their
    producer go away), freezes the objects it inherited (no finalizer of this process runs in
    it), replays the ring and leaves by ``os._exit``."""
    import gc

    from kinteach.record import logproc

    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return _Forked(pid)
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
        code = logproc.run(*fds, tmp, str(path), force)
    except BaseException:  # noqa: BLE001 - the ring's status tells the producer
        code = 1
    finally:
        os._exit(code)


def _start(fds: list[int], tmp: str, path: Path, force: bool) -> subprocess.Popen | _Forked:
    """Start the log process with ``fds`` = (output temp file, ring, doorbell in, doorbell out)
    in its own session (terminal signals reach this process only): a fork on Linux
    (``KINTEACH_LOG_PROCESS=spawn`` starts a new interpreter instead, as on other systems)."""
    # fork on Linux only: on macOS a forked child of a process that loaded system frameworks
    # (GL, Cocoa) may crash, so there the log process is a new interpreter
    forking = sys.platform.startswith("linux") and hasattr(os, "fork")
    if forking and os.environ.get("KINTEACH_LOG_PROCESS", "fork") != "spawn":
        return _fork(fds, tmp, path, force)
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


class BackgroundRunLogWriter(RunLogWriter):
    """``RunLogWriter`` for a path target, written by a log process (module docstring)."""

    def __init__(
        self,
        target: str | os.PathLike,
        *,
        force: bool = False,
        metadata: Mapping[str, str] = {},  # noqa: B006 - read only
        urdf_text: str | None = None,
        urdf_name: str = "robot.urdf",
        background: bool | None = None,
    ) -> None:
        run_metadata(metadata)  # the synchronous writer's ValueErrors, here
        self.closed = False
        self._summary: Mapping[str, Any] | None = None
        self._names: dict[str, str] = {}
        self._joint_names = None
        self._templates: dict[tuple, str] = {}
        self._end_ns = 0
        self._sids: dict[Any, int] = {}
        self._tube_sids: dict[tuple, int] = {}  # (frame, has dev_r, has radius_r) -> id
        self._flat: dict[str, tuple] = {}  # topic -> (key, structure id, value count) of the last
        self._js: tuple[Any, tuple, int] | None = None  # (names object, lengths, id)
        self._tf: tuple[Any, str, Any, tuple] | None = None  # (links object, parent, key)
        self._buf = bytearray()
        from kinteach import native

        k = native.kernels()
        self._kernels = k
        self._pack = None if k is None else k.pack_floats  # None: struct packs lists of floats
        self._path = p = check_output_path(target, force=force)
        fd, self._tmp = make_temp(p)
        self._fd = fd  # the temp file, until the log process (or close) takes it
        self._force = force
        self._proc: subprocess.Popen | _Forked | None = None
        self._ring: Ring | None = None
        self._flush_at = START_BYTES  # FLUSH_BYTES once the log process runs
        self._finalizer = weakref.finalize(self, _drop, fd, self._tmp)
        init = {"metadata": dict(metadata), "urdf_text": urdf_text, "urdf_name": urdf_name}
        self._buf += wire.record(wire.INIT, json.dumps(init).encode("utf-8"))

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
            self._finalizer = weakref.finalize(self, _cleanup, self._ring, None)
            self._proc = _start(child_fds, self._tmp, self._path, self._force)
            self._fd = -1  # the log process has the temp file now
            self._finalizer.detach()
            self._finalizer = weakref.finalize(self, _cleanup, self._ring, self._proc)
        finally:
            started = self._proc is not None
            if not started:  # cut short (a signal): keep the temp file here, close replays it
                self._finalizer.detach()
                if self._ring is not None:
                    with contextlib.suppress(Exception):
                        self._ring.close()
                    self._ring = None
                self._finalizer = weakref.finalize(self, _drop, self._fd, self._tmp)
            for f in child_fds[0 if started else 1 :]:  # the log process has its copies
                with contextlib.suppress(OSError):
                    os.close(f)
        self._flush_at = FLUSH_BYTES

    # ---- plumbing ------------------------------------------------------------------------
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
        head0 = self._ring.head
        try:
            self._ring.publish(data, self._alive)
        except BaseException:  # keep what was not committed, in order (Ctrl-C while waiting)
            self._buf = data[self._ring.head - head0 :] + self._buf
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
        except _PACK_ERRORS:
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

    # ---- topics (fast paths; anything unusual takes RunLogWriter's own path) ------------------
    def joint_state(self, t: float, names: Sequence[str], q: Any, qd: Any, tau: Any) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        if self._pack is not None:
            lens = (_n1(q), _n1(qd), _n1(tau))
            js = self._js
            if js is not None and js[1] == lens and (js[0] is names or js[0] == tuple(names)):
                if self._put_parts(js[2], (float(t), q, qd, tau)):
                    return
        vals = [float(t)]
        lens = (_extend(vals, q), _extend(vals, qd), _extend(vals, tau))
        js = self._js  # (names as a tuple, lengths, id): a list may change between calls
        if js is None or js[1] != lens or (js[0] is not names and js[0] != tuple(names)):
            nt = tuple(names)
            sid = self._sid(("joint_state", nt, *lens)) if _strs(*nt) else None
            if sid is None:
                return super().joint_state(t, names, q, qd, tau)
            js = self._js = (nt, lens, sid)
        if not self._put_sid(js[2], vals):
            super().joint_state(t, names, q, qd, tau)

    def frames(self, t: float, poses: Mapping[str, tuple[Any, Any, Any, Any]]) -> None:
        time_ns(t)
        if not _strs(*poses):
            return super().frames(t, poses)
        if self._pack is not None and self._frames_fast(t, poses):
            return
        vals = [float(t)]
        layout = []
        for name in sorted(poses):
            pos, quat, ref_pos, ref_quat = poses[name]
            n_p = _extend(vals, pos)
            n_q = _extend(vals, quat)
            n_r = -1 if ref_pos is None else _extend(vals, ref_pos)
            if n_r >= 0 and n_r != n_p:  # math.dist refuses it: the synchronous path raises
                return super().frames(t, poses)
            n_rq = -1 if ref_quat is None else _extend(vals, ref_quat)
            layout.append((name, n_p, n_q, n_r, n_rq))
        if not self._put(("frames", tuple(layout)), vals):
            super().frames(t, poses)

    def _frames_fast(self, t: float, poses: Mapping[str, tuple[Any, Any, Any, Any]]) -> bool:
        """``frames`` by ``pack_floats``; False when a part is unusual (then the list path)."""
        parts: list = [float(t)]
        layout = []
        for name in sorted(poses):
            pos, quat, ref_pos, ref_quat = poses[name]
            n_p, n_q = _n1(pos), _n1(quat)
            n_r = -1 if ref_pos is None else _n1(ref_pos)
            n_rq = -1 if ref_quat is None else _n1(ref_quat)
            if n_p < 0 or n_q < 0 or (ref_pos is not None and n_r != n_p):
                return False
            if ref_quat is not None and n_rq < 0:
                return False
            parts.append(pos)
            parts.append(quat)
            if ref_pos is not None:
                parts.append(ref_pos)
            if ref_quat is not None:
                parts.append(ref_quat)
            layout.append((name, n_p, n_q, n_r, n_rq))
        if self.closed:
            raise ValueError("run log is closed")
        sid = self._sid(("frames", tuple(layout)))
        return sid is not None and self._put_parts(sid, tuple(parts))

    def _frames_structure(self, layout: tuple) -> tuple:
        """(layout, structure id or None, value count) of a flat /frames layout, kept for the
        next sample (the layout rarely changes)."""
        last = self._flat.get("frames")
        if last is None or last[0] != layout:
            n = sum(e[1] + e[2] + max(e[3], 0) + max(e[4], 0) for e in layout)
            sid = self._sid(("frames", layout)) if _strs(*(e[0] for e in layout)) else None
            last = self._flat["frames"] = (layout, sid, n)
        return last

    def frames_flat(self, t: float, layout: tuple, vals: list[float]) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        last = self._frames_structure(layout)
        if last[1] is None or len(vals) != last[2] or not self._put_flat(last[1], t, vals):
            super().frames_flat(t, layout, vals)

    def frames_views(
        self, t: float, layout: tuple, views: tuple, refs: tuple, ref_Rs: tuple
    ) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        last = self._frames_structure(layout)
        k = self._kernels
        if last[1] is None or k is None:
            return super().frames_views(t, layout, views, refs, ref_Rs)
        n = k.pack_frames(self._buf, last[1], float(t), views, refs, ref_Rs)
        if n != last[2] + 1:  # a layout that does not match the values: undo, say so
            del self._buf[len(self._buf) - 8 * (n + 1) :]
            raise ValueError(f"/frames layout holds {last[2]} values, got {n - 1}")
        if len(self._buf) >= self._flush_at:
            self._flush()

    def wrench_flat(
        self, t: float, items: tuple, vals: list[float], n_tau: int, n_f: int, link: str | None
    ) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        key = ("wrench", items, n_tau, n_f, link)
        last = self._flat.get("wrench")
        if last is None or last[0] != key:
            n = sum(e[2] + e[3] for e in items) + max(n_tau, 0) + max(n_f, 0)
            ok = _strs(*(e[0] for e in items)) and all(e[1] is None or _strs(e[1]) for e in items)
            ok = ok and all(e[2] >= 3 for e in items) and (link is None or _strs(link))
            last = self._flat["wrench"] = (key, self._sid(key) if ok else None, n)
        if last[1] is None or len(vals) != last[2] or not self._put_flat(last[1], t, vals):
            super().wrench_flat(t, items, vals, n_tau, n_f, link)

    def _put_flat(self, sid: int, t: float, vals: list[float]) -> bool:
        """One float record ``[t, *vals]``; False if a value is not a number."""
        if self._pack is not None:
            return self._put_parts(sid, (float(t), vals))
        return self._put_sid(sid, [float(t), *vals])

    def transforms_xyzquat(self, t: float, parent: str, links: Sequence[str], poses: Any) -> None:
        X = np.asarray(poses, dtype=float)
        if X.shape != (len(links), 7):
            raise ValueError(f"/tf poses must be ({len(links)}, 7), got {X.shape}")
        time_ns(t)
        tf = self._tf
        if tf is None or tf[1] != parent or (tf[0] is not links and tf[0] != tuple(links)):
            names = tuple(links)
            if not _strs(parent, *names):
                return super().transforms_xyzquat(t, parent, links, poses)
            tf = self._tf = (names, parent, ("tf", parent, names))
        if self.closed:
            raise ValueError("run log is closed")
        sid = self._sid(tf[2])
        if sid is None:
            return super().transforms_xyzquat(t, parent, links, poses)
        body = X.tobytes()
        self._buf += wire.HDR.pack(sid, 8 + len(body)) + _D.pack(float(t)) + body
        if len(self._buf) >= self._flush_at:
            self._flush()

    def wrench(
        self,
        t: float,
        *,
        applied: Sequence[Any],
        tau_ext_est: Any,
        f_est: Any,
        contact_link: str | None,
    ) -> None:
        time_ns(t)
        vals = [float(t)]
        items = []
        for a in applied:
            if isinstance(a, Mapping):
                frame, point, force, label = a["frame"], a["point"], a["force"], a.get("label")
            else:
                frame, point, force = a.frame, a.point_offset, a.force
                label = getattr(a, "label", None)
            f, pt = _floats(force), _floats(point)
            if not label:
                label = None
            if len(f) < 3 or not _strs(frame) or not (label is None or _strs(label)):
                return self._wrench_sync(t, applied, tau_ext_est, f_est, contact_link)
            vals += f
            vals += pt
            items.append((frame, label, len(f), len(pt)))
        n_tau = n_f = -1
        if tau_ext_est is not None:
            tv = _floats(tau_ext_est)
            vals += tv
            n_tau = len(tv)
        if f_est is not None:
            fv = _floats(f_est)
            vals += fv
            n_f = len(fv)
        if not (contact_link is None or _strs(contact_link)):
            return self._wrench_sync(t, applied, tau_ext_est, f_est, contact_link)
        key = ("wrench", tuple(items), n_tau, n_f, contact_link)
        if not self._put(key, vals):
            self._wrench_sync(t, applied, tau_ext_est, f_est, contact_link)

    def _wrench_sync(self, t, applied, tau_ext_est, f_est, contact_link) -> None:  # noqa: ANN001
        super().wrench(
            t, applied=applied, tau_ext_est=tau_ext_est, f_est=f_est, contact_link=contact_link
        )

    def interaction(self, t: float, frame: str, active: bool, force_norm: float) -> None:
        time_ns(t)
        f = float(force_norm)
        if not _strs(frame) or not self._put(("interaction", frame, bool(active)), [float(t), f]):
            super().interaction(t, frame, active, force_norm)

    def ttc(self, t: float, definition: str, weights: Sequence[float]) -> None:
        time_ns(t)
        w = _floats(weights)
        if not _strs(definition) or not self._put(("ttc", definition, len(w)), [float(t), *w]):
            super().ttc(t, definition, weights)

    def tube(
        self,
        t: float,
        frame: str,
        deviation_t: float,
        radius_t: float,
        deviation_r: float | None,
        radius_r: float | None,
    ) -> None:
        time_ns(t)
        vals = [float(t), float(deviation_t), float(radius_t)]
        if deviation_r is not None:
            vals.append(float(deviation_r))
        if radius_r is not None:
            vals.append(float(radius_r))
        key = ("tube", frame, deviation_r is not None, radius_r is not None)
        if not _strs(frame) or not self._put(key, vals):
            super().tube(t, frame, deviation_t, radius_t, deviation_r, radius_r)

    def tubes(self, t: float, rows: Sequence[tuple]) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        sids = self._tube_sids
        tf = float(t)
        for row in rows:
            frame, dev_t, rad_t, dev_r, rad_r = row
            key = (frame, dev_r is not None, rad_r is not None)
            sid = sids.get(key)
            if sid is None:
                sid = self._sid(("tube", *key)) if _strs(frame) else None
                if sid is None:
                    super().tube(t, frame, dev_t, rad_t, dev_r, rad_r)
                    continue
                sids[key] = sid
            vals = [tf, dev_t, rad_t]
            if dev_r is not None:
                vals.append(dev_r)
            if rad_r is not None:
                vals.append(rad_r)
            if not self._put_sid(sid, vals):
                super().tube(t, frame, dev_t, rad_t, dev_r, rad_r)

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
        self._buf = bytearray(wire.record(wire.ABORT, b"")) if self._proc is not None else b""
        try:
            if self._proc is not None:
                self._finish(timeout=JOIN_TIMEOUT_S)
        except Exception:  # noqa: BLE001 - aborting: the output goes whatever happened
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
            state = self._ring.state()
            self._ring.close()
        if state[0] != DONE:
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

    def _raise_failure(self, state: tuple[int, int, str] | None = None) -> None:
        code, kind, message = self._ring.state() if state is None else state
        if code != FAILED:
            return
        if kind == FAIL_OS:
            raise InputError(f"cannot write: {message}", path=self._path)
        if kind == FAIL_INPUT:
            raise InputError(message)  # it names the file already
        raise RuntimeError(f"run-log process failed: {message}")
