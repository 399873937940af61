"""A run-log writer whose JSON formatting, compression and file writes run in a log process.

``BackgroundRunLogWriter`` has ``RunLogWriter``'s API (``record.open_run_log(path)`` returns one,
see ``factory.background_wanted``). Its topic methods pack the call's floats into records
(:mod:`kinteach.record.wire`; their cost: docs/house.md) and append them to a buffer that
goes, every ``FLUSH_BYTES``, into a shared-memory ring (:mod:`kinteach.record.ring`). The log
process (:mod:`kinteach.record.logproc`) replays the records on a synchronous ``RunLogWriter``: the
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
- the log process is a fork of this one (``KINTEACH_LOG_PROCESS=spawn`` starts a new
  interpreter instead, which has to import what it needs): it closes every inherited
  descriptor but its own four, freezes the inherited objects (none of this process's
  finalizers runs there) and leaves by ``os._exit``;
- the log process ignores Ctrl-C and SIGTERM sent to the terminal's process group (its own
  session): the loop catches them and closes the log with status "interrupted". If this
  process dies without closing (SIGKILL), the log process sees its doorbell pipe close, deletes
  the temp file and exits: nothing is written after this process is gone (a CI clean-up that
  follows the kill never races a late file). The temp file carries this process's pid, so
  should both die at once the next write to the same target removes it
  (``fileio.clean_stale_temps``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from kinteach.record import wire
from kinteach.record.encode import TopicEncoder, applied_fields
from kinteach.record.format import run_metadata, time_ns
from kinteach.record.jsontext import F64, floats
from kinteach.record.producer import RecordProducer
from kinteach.record.writer import RunLogWriter

_D = wire.doubles(1)


class JointStateShape(NamedTuple):
    """The shape of the last ``/joint_state`` call: its names, value counts and structure."""

    names: Sequence[str]  # the caller's object (a tuple of the names once they change)
    lengths: tuple[int, int, int]  # values of q, qd, tau
    sid: int  # structure id


class FlatShape(NamedTuple):
    """The shape of the last ``frames_flat``/``wrench_flat`` call of a topic."""

    key: tuple  # its layout (frames) or structure key (wrench)
    sid: int | None  # structure id, None: the synchronous path
    n_values: int  # float values per call after t


class TfShape(NamedTuple):
    """The shape of the last ``/tf`` call."""

    links: Sequence[str]
    parent: str
    key: tuple  # structure key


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
    f = floats(x)
    vals += f
    return len(f)


def _n1(x: Any) -> int:
    """The value count of ``x`` when ``pack_floats`` takes it as it is (a list or tuple, or a
    1-D C-contiguous float64 array), else -1 (then ``_extend``'s path)."""
    tx = type(x)
    if tx is list or tx is tuple:
        return len(x)
    if tx is np.ndarray and x.ndim == 1 and x.dtype == F64 and x.flags.c_contiguous:
        return x.shape[0]
    return -1


_PACK_ERRORS = (TypeError, ValueError, BufferError, OverflowError)


def _strs(*xs: Any) -> bool:
    return all(type(x) is str for x in xs)


class BackgroundRunLogWriter(RecordProducer, RunLogWriter):
    """``RunLogWriter`` for a path target, written by a log process (module docstring)."""

    def __init__(
        self,
        target: str | os.PathLike,
        *,
        force: bool = False,
        metadata: Mapping[str, str] = {},
        urdf_text: str | None = None,
        urdf_name: str = "robot.urdf",
    ) -> None:
        run_metadata(metadata)  # the synchronous writer's ValueErrors, here
        self._enc = TopicEncoder()  # RunLogWriter's, for the calls formatted here
        self._tube_sids: dict[tuple, int] = {}  # (frame, has dev_r, has radius_r) -> id
        self._flat: dict[str, FlatShape] = {}  # topic -> the shape of its last flat call
        self._js: JointStateShape | None = None
        self._tf: TfShape | None = None
        init = {"metadata": dict(metadata), "urdf_text": urdf_text, "urdf_name": urdf_name}
        self._init_producer(target, force, json.dumps(init).encode("utf-8"))

    # ---- topics (fast paths; anything unusual takes RunLogWriter's own path) ------------------
    def joint_state(self, t: float, names: Sequence[str], q: Any, qd: Any, tau: Any) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        if self._pack is not None:
            lens = (_n1(q), _n1(qd), _n1(tau))
            js = self._js
            if (
                js is not None
                and js.lengths == lens
                and (js.names is names or js.names == tuple(names))
                and self._put_parts(js.sid, (float(t), q, qd, tau))
            ):
                return
        vals = [float(t)]
        lens = (_extend(vals, q), _extend(vals, qd), _extend(vals, tau))
        js = self._js  # names kept as a tuple: a list may change between calls
        if js is None or js.lengths != lens or (js.names is not names and js.names != tuple(names)):
            nt = tuple(names)
            sid = self._sid(("joint_state", nt, *lens)) if _strs(*nt) else None
            if sid is None:
                return super().joint_state(t, names, q, qd, tau)
            js = self._js = JointStateShape(nt, lens, sid)
        if not self._put_sid(js.sid, vals):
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

    def _frames_structure(self, layout: tuple) -> FlatShape:
        """The shape of a flat /frames layout, kept for the next sample (the layout rarely
        changes)."""
        last = self._flat.get("frames")
        if last is None or last.key != layout:
            n = sum(e[1] + e[2] + max(e[3], 0) + max(e[4], 0) for e in layout)
            sid = self._sid(("frames", layout)) if _strs(*(e[0] for e in layout)) else None
            last = self._flat["frames"] = FlatShape(layout, sid, n)
        return last

    def frames_flat(self, t: float, layout: tuple, vals: list[float]) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        last = self._frames_structure(layout)
        if last.sid is None or len(vals) != last.n_values or not self._put_flat(last.sid, t, vals):
            super().frames_flat(t, layout, vals)

    def frames_views(
        self, t: float, layout: tuple, views: tuple, refs: tuple, ref_Rs: tuple
    ) -> None:
        time_ns(t)
        if self.closed:
            raise ValueError("run log is closed")
        last = self._frames_structure(layout)
        k = self._kernels
        if last.sid is None or k is None:
            return super().frames_views(t, layout, views, refs, ref_Rs)
        n = k.pack_frames(self._buf, last.sid, float(t), views, refs, ref_Rs)
        if n != last.n_values + 1:  # a layout that does not match the values: undo, say so
            del self._buf[len(self._buf) - 8 * (n + 1) :]
            raise ValueError(f"/frames layout holds {last.n_values} values, got {n - 1}")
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
        if last is None or last.key != key:
            n = sum(e[2] + e[3] for e in items) + max(n_tau, 0) + max(n_f, 0)
            ok = _strs(*(e[0] for e in items)) and all(e[1] is None or _strs(e[1]) for e in items)
            ok = ok and all(e[2] >= 3 for e in items) and (link is None or _strs(link))
            last = self._flat["wrench"] = FlatShape(key, self._sid(key) if ok else None, n)
        if last.sid is None or len(vals) != last.n_values or not self._put_flat(last.sid, t, vals):
            super().wrench_flat(t, items, vals, n_tau, n_f, link)

    def transforms_xyzquat(self, t: float, parent: str, links: Sequence[str], poses: Any) -> None:
        X = np.asarray(poses, dtype=float)
        if X.shape != (len(links), 7):
            raise ValueError(f"/tf poses must be ({len(links)}, 7), got {X.shape}")
        time_ns(t)
        tf = self._tf
        if (
            tf is None
            or tf.parent != parent
            or (tf.links is not links and tf.links != tuple(links))
        ):
            names = tuple(links)
            if not _strs(parent, *names):
                return super().transforms_xyzquat(t, parent, links, poses)
            tf = self._tf = TfShape(names, parent, ("tf", parent, names))
        if self.closed:
            raise ValueError("run log is closed")
        sid = self._sid(tf.key)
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
            frame, point, force, label = applied_fields(a)
            f, pt = floats(force), floats(point)
            if not label:
                label = None
            if len(f) < 3 or not _strs(frame) or not (label is None or _strs(label)):
                return self._wrench_sync(t, applied, tau_ext_est, f_est, contact_link)
            vals += f
            vals += pt
            items.append((frame, label, len(f), len(pt)))
        n_tau = n_f = -1
        if tau_ext_est is not None:
            tv = floats(tau_ext_est)
            vals += tv
            n_tau = len(tv)
        if f_est is not None:
            fv = floats(f_est)
            vals += fv
            n_f = len(fv)
        if not (contact_link is None or _strs(contact_link)):
            return self._wrench_sync(t, applied, tau_ext_est, f_est, contact_link)
        key = ("wrench", tuple(items), n_tau, n_f, contact_link)
        if not self._put(key, vals):
            self._wrench_sync(t, applied, tau_ext_est, f_est, contact_link)

    def _wrench_sync(self, t, applied, tau_ext_est, f_est, contact_link) -> None:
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
        w = floats(weights)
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
