"""The byte stream between the run loop and its log process: records, and their replay.

Every record is ``<II`` (code, payload bytes) and a payload:

========== ==================================================================================
code       payload
========== ==================================================================================
INIT       JSON ``{"metadata", "urdf_text", "urdf_name"}``: the writer's constructor arguments
DEFINE     ``<I`` structure id + JSON of a structure key (below)
RAW        ``<qI`` ns, topic length + topic (UTF-8) + the message's JSON bytes
SUMMARY    the summary attachment's JSON bytes
CLOSE      the status (ASCII)
ABORT      (empty)
>= FIRST   a structure's floats: ``<d`` t, then the structure's values (float64 each)
========== ==================================================================================

A structure key names a topic call's shape: everything that is not a float (names, labels,
lengths, which optional parts are None). It is sent once (DEFINE); then each call sends only
its floats. ``Replayer`` turns the records back into the same calls on a synchronous
``RunLogWriter``, with the same float values (float64 round trip), so the file has the same
bytes as one written directly. Keys (JSON lists)::

    ["joint_state", names, nq, nqd, ntau]
    ["frames", [[name, npos, nquat, nref_pos | -1, nref_quat | -1], ...]]    (sorted names)
    ["tf", parent, links]                                                   (7 floats a link)
    ["wrench", [[frame, label | null, nforce, npoint], ...], ntau | -1, nf | -1, link | null]
    ["interaction", frame, active]
    ["ttc", definition, n]
    ["tube", frame, has_deviation_r, has_radius_r]
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from typing import Any

import numpy as np

INIT, DEFINE, RAW, SUMMARY, CLOSE, ABORT = 1, 2, 3, 4, 5, 6
FIRST_STRUCTURE = 16

HDR = struct.Struct("<II")
SID = struct.Struct("<I")
RAW_HEAD = struct.Struct("<qI")

_doubles: dict[int, struct.Struct] = {}


def doubles(n: int) -> struct.Struct:
    """The (cached) ``Struct`` of ``n`` little-endian float64."""
    s = _doubles.get(n)
    if s is None:
        s = _doubles[n] = struct.Struct(f"<{n}d")
    return s


_records: dict[int, struct.Struct] = {}


def float_record(n: int) -> struct.Struct:
    """The (cached) ``Struct`` of a float record: header ``<II`` and ``n`` float64."""
    s = _records.get(n)
    if s is None:
        s = _records[n] = struct.Struct(f"<II{n}d")
    return s


def record(code: int, payload: bytes) -> bytes:
    """A control record."""
    return HDR.pack(code, len(payload)) + payload


def key_json(key: tuple) -> bytes:
    """A structure key as JSON (tuples become lists; any str round-trips)."""
    return json.dumps(key, ensure_ascii=True, separators=(",", ":")).encode("ascii")


class StreamError(RuntimeError):
    """The record stream is not what the producer sends (a bug, or a torn stream)."""


class Replayer:
    """Replays records on a synchronous writer made by ``make_writer(init)`` at INIT.

    ``feed(data)`` consumes bytes (records may span calls) and returns the status of a CLOSE
    (``"ok"``, ...), ``"<abort>"`` for ABORT, or None while the stream goes on; after CLOSE the
    writer is closed (summary, status, indexes), after ABORT it is left to the caller.
    """

    def __init__(self, make_writer: Callable[[dict], Any]) -> None:
        self._make = make_writer
        self.writer: Any = None
        self._pending = bytearray()
        self._handlers: dict[int, Callable[[tuple], None]] = {}

    def feed(self, data: bytes) -> str | None:
        buf = self._pending
        buf += data
        off, n = 0, len(buf)
        handlers = self._handlers
        result = None
        try:
            while n - off >= 8:
                code, nb = HDR.unpack_from(buf, off)
                start = off + 8
                if n - start < nb:
                    break
                off = start + nb
                if code >= FIRST_STRUCTURE:
                    h = handlers.get(code)
                    if h is None or nb % 8:
                        raise StreamError(f"record of unknown structure {code}")
                    h(doubles(nb // 8).unpack_from(buf, start))
                    continue
                payload = bytes(buf[start:off])
                if code == RAW:
                    ns, tlen = RAW_HEAD.unpack_from(payload)
                    topic = payload[12 : 12 + tlen].decode("utf-8")
                    self._require()._write_json(topic, ns, payload[12 + tlen :])
                elif code == DEFINE:
                    (sid,) = SID.unpack_from(payload)
                    handlers[sid] = self._handler(json.loads(payload[4:]))
                elif code == INIT:
                    if self.writer is not None:
                        raise StreamError("second INIT record")
                    self.writer = self._make(json.loads(payload))
                elif code == SUMMARY:
                    self._require()._set_summary_json(payload)
                elif code == CLOSE:
                    status = payload.decode("ascii")
                    self._require().close(status)
                    result = status
                    break
                elif code == ABORT:
                    result = "<abort>"
                    break
                else:
                    raise StreamError(f"unknown record code {code}")
        finally:
            del buf[:off]
        return result

    def _require(self) -> Any:
        if self.writer is None:
            raise StreamError("record before INIT")
        return self.writer

    # ---- one decoder per structure key -------------------------------------------------------
    def _handler(self, key: list) -> Callable[[tuple], None]:
        w = self._require()
        kind = key[0]
        if kind == "joint_state":
            names = tuple(key[1])
            a = 1 + key[2]
            b = a + key[3]

            def joint_state(v: tuple) -> None:
                w.joint_state(v[0], names, v[1:a], v[a:b], v[b:])

            return joint_state
        if kind == "frames":
            layout = []
            i = 1
            for name, n_p, n_q, n_r, n_rq in key[1]:
                layout.append((name, i, n_p, n_q, n_r, n_rq))
                i += n_p + n_q + max(n_r, 0) + max(n_rq, 0)

            def frames(v: tuple) -> None:
                poses = {}
                for name, i, n_p, n_q, n_r, n_rq in layout:
                    j = i + n_p
                    k = j + n_q
                    ref = None if n_r < 0 else v[k : k + n_r]
                    k += max(n_r, 0)
                    rq = None if n_rq < 0 else v[k : k + n_rq]
                    poses[name] = (v[i:j], v[j : j + n_q], ref, rq)
                w.frames(v[0], poses)

            return frames
        if kind == "tf":
            parent, links = key[1], tuple(key[2])
            n = len(links)

            def tf(v: tuple) -> None:
                w.transforms_xyzquat(v[0], parent, links, np.array(v[1:]).reshape(n, 7))

            return tf
        if kind == "wrench":
            items, n_tau, n_f, link = key[1], key[2], key[3], key[4]

            def wrench(v: tuple) -> None:
                applied, i = [], 1
                for frame, label, n_force, n_point in items:
                    j = i + n_force
                    applied.append(
                        {
                            "frame": frame,
                            "point": v[j : j + n_point],
                            "force": v[i:j],
                            "label": label,
                        }
                    )
                    i = j + n_point
                tau = None if n_tau < 0 else v[i : i + n_tau]
                i += max(n_tau, 0)
                f = None if n_f < 0 else v[i : i + n_f]
                w.wrench(v[0], applied=applied, tau_ext_est=tau, f_est=f, contact_link=link)

            return wrench
        if kind == "interaction":
            frame, active = key[1], bool(key[2])
            return lambda v: w.interaction(v[0], frame, active, v[1])
        if kind == "ttc":
            definition = key[1]
            return lambda v: w.ttc(v[0], definition, v[1:])
        if kind == "tube":
            frame, has_dr, has_rr = key[1], key[2], key[3]

            def tube(v: tuple) -> None:
                dr = v[3] if has_dr else None
                rr = (v[4] if has_dr else v[3]) if has_rr else None
                w.tube(v[0], frame, v[1], v[2], dr, rr)

            return tube
        raise StreamError(f"unknown structure kind {kind!r}")
