"""Streaming writer of kinteach run logs (MCAP, zstd chunks, JSON messages).

Determinism: timestamps are sim time (ns from 0); JSON is written with sorted keys, compact
separators and Python's shortest round-trip float repr (so a value reads back bit-identical);
the chunk size is fixed; attachments and metadata carry no wall-clock time. The same calls give
the same bytes. Non-finite numbers are written as ``null`` (JSON has no NaN) and read back as NaN.

Speed: the topic methods build their JSON from string templates (the bytes ``dumps`` would give
for the same payload, sorted keys and ``float.__repr__`` included; tests/record checks this),
several times cheaper than ``json``; anything unusual (a key that is not a string, an odd type)
takes the ``dumps`` path.

Memory stays flat: messages go into one chunk buffer (``CHUNK_SIZE`` bytes, uncompressed) that
is compressed and written out when full; only the small per-chunk indexes stay in memory.
"""

# ruff: noqa: UP031 - %-templates keep the JSON braces readable (no {{ }} escaping)

from __future__ import annotations

import contextlib
import math
import os
import struct
import sys
from collections.abc import Mapping, Sequence
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, BinaryIO, cast

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

from kinteach.errors import DivergenceError, InputError
from kinteach.fileio import CountingWriter, atomic_output
from kinteach.record.format import (
    META_RUN,
    META_STATUS,
    STATUSES,
    SUMMARY_NAME,
    run_metadata,
    time_ns,
)
from kinteach.record.jsontext import (
    all_finite,
    dumps,
    float_slots,
    floats,
    json_array,
    json_number,
    json_opt_array,
    json_opt_string,
    json_string,
    template_literal,
)
from kinteach.record.schemas import GENERIC, TOPIC_SCHEMAS, schema_bytes
from kinteach.version import __version__

CHUNK_SIZE = 256 << 10  # bytes of uncompressed messages per chunk (fixed: part of determinism;
# small enough that closing a log compresses and indexes little: ~4 ms at close, not ~15)


class RunLogWriter:
    """Writes one run log. Use as a context manager, or call ``close`` yourself.

    Args:
        target: a path (written atomically: temp file beside it, moved into place at close),
            ``"-"`` (stdout), or a binary stream (a pipe works; it is not closed).
        force: overwrite an existing file.
        metadata: string key/values for the ``kinteach`` metadata record (e.g. ``robot``,
            ``frame`` = the primitive's frame, ``primitive_sha256``, ``config`` = resolved
            configuration as JSON); ``format``, ``format_version`` and ``kinteach_version`` are
            added.
        urdf_text: the robot's URDF, attached as ``urdf_name`` and sent on
            ``/robot_description``.

    Always writes in this process; ``record.open_run_log`` gives a writer that hands the work
    to a log process where it can (``BackgroundRunLogWriter``, same API and bytes).

    An exception inside ``with`` still finishes the file, with status ``"diverged"`` for a
    DivergenceError and ``"interrupted"`` otherwise (KeyboardInterrupt included), and re-raises;
    an InputError instead drops the file (bad input leaves no output, docs/design.md 3.1).
    """

    def __init__(
        self,
        target: str | os.PathLike[str] | BinaryIO,
        *,
        force: bool = False,
        metadata: Mapping[str, str] = {},
        urdf_text: str | None = None,
        urdf_name: str = "robot.urdf",
    ) -> None:
        from mcap.writer import CompressionType, Writer

        self._stack = contextlib.ExitStack()
        if isinstance(target, str | os.PathLike):
            stream = self._stack.enter_context(atomic_output(target, force=force, mode="wb"))
        else:
            stream = target
        self._out = CountingWriter(stream)
        out = cast(IO[bytes], self._out)  # duck-typed: mcap calls write, tell and flush
        self._mcap = Writer(out, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"kinteach {__version__}")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._summary: Mapping[str, Any] | None = None
        self._end_ns = 0
        self._names: dict[str, str] = {}  # name -> its JSON string literal
        self._joint_names: tuple[tuple[str, ...], str] | None = None  # names, their JSON
        self._templates: dict[tuple, str] = {}  # message structure -> its %-template
        self.closed = False
        self._summary_json: bytes | None = None
        self._mcap.add_metadata(META_RUN, run_metadata(metadata))
        if urdf_text is not None:
            data = urdf_text.encode("utf-8")
            self._mcap.add_attachment(0, 0, urdf_name, "application/xml", data)
            self._write("/robot_description", 0.0, {"data": urdf_text})

    # ---- context manager -------------------------------------------------------------------
    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None:
            self.close("ok")
        elif isinstance(exc, InputError):  # bad input: exit 2 leaves no output (docs/design.md 3.1)
            self.abort(exc)
        else:
            self.close("diverged" if isinstance(exc, DivergenceError) else "interrupted")

    # ---- low level ---------------------------------------------------------------------------
    def _channel(self, topic: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            name, schema = TOPIC_SCHEMAS.get(topic, ("kinteach.Generic", GENERIC))
            sid = self._schemas.get(name)
            if sid is None:
                sid = self._mcap.register_schema(name, "jsonschema", schema_bytes(schema))
                self._schemas[name] = sid
            cid = self._mcap.register_channel(topic, "json", sid)
            self._channels[topic] = cid
        return cid

    def _write(self, topic: str, t: float, payload: Mapping[str, Any]) -> None:
        self._write_json(topic, time_ns(t), dumps(payload))

    def _write_json(self, topic: str, ns: int, data: bytes) -> None:
        """One message: ``data`` the JSON bytes, ``ns`` the time (``time_ns``)."""
        if self.closed:
            raise ValueError("run log is closed")
        if ns > self._end_ns:
            self._end_ns = ns
        cid = self._channels.get(topic)
        if cid is None:
            cid = self._channel(topic)
        self._mcap.add_message(cid, ns, data, ns)

    def _str(self, name: str) -> str:
        """The JSON literal of a (frame, link, joint) name, cached."""
        lit = self._names.get(name)
        if lit is None:
            if not isinstance(name, str):
                raise TypeError(f"names are strings, got {name!r}")
            lit = self._names[name] = json_string(name)
        return lit

    # ---- topics ------------------------------------------------------------------------------
    def joint_state(
        self, t: float, names: Sequence[str], q: ArrayLike, qd: ArrayLike, tau: ArrayLike
    ) -> None:
        """``/joint_state``: q (nq,) rad|m, qd (nv,) per s, tau (nv,) commanded N m|N."""
        ns = time_ns(t)
        cached = self._joint_names
        if cached is None or cached[0] is not names and cached[0] != tuple(names):
            cached = (tuple(names), "[" + ",".join(map(self._str, names)) + "]")
            self._joint_names = cached
        qv, qdv, tv = floats(q), floats(qd), floats(tau)
        vals = qv + qdv + tv
        if all_finite(vals):  # one %-template per structure: ~0.3 us per float
            key = ("/joint_state", cached[1], len(qv), len(qdv), len(tv))
            tmpl = self._templates.get(key)
            if tmpl is None:
                tmpl = self._templates[key] = '{"names":%s,"q":[%s],"qd":[%s],"tau":[%s]}' % (
                    template_literal(cached[1]),
                    float_slots(len(qv)),
                    float_slots(len(qdv)),
                    float_slots(len(tv)),
                )
            body = tmpl % tuple(vals)
        else:
            body = '{"names":%s,"q":%s,"qd":%s,"tau":%s}' % (
                cached[1],
                json_array(qv),
                json_array(qdv),
                json_array(tv),
            )
        self._write_json("/joint_state", ns, body.encode())

    def frames(self, t: float, poses: Mapping[str, tuple[Any, Any, Any, Any]]) -> None:
        """``/frames``: name -> (pos (3,) m, quat_wxyz (4,), ref_pos (3,)|None, ref_quat|None),
        world frame; ``error_m`` = |pos - ref_pos| is added."""
        ns = time_ns(t)
        key: list = ["/frames"]
        vals: list[float] = []
        for name in sorted(poses):
            pos, quat, ref_pos, ref_quat = poses[name]
            p, qu = floats(pos), floats(quat)
            if ref_pos is None:
                r = None
                vals += p
                vals += qu
            else:
                r = floats(ref_pos)
                vals.append(math.dist(p, r))
                vals += p
                vals += qu
                vals += r
            rq = None if ref_quat is None else floats(ref_quat)
            if rq is not None:
                vals += rq
            key.append(
                (name, len(p), len(qu), -1 if r is None else len(r), -1 if rq is None else len(rq))
            )
        if not all_finite(vals):
            self._frames_general(ns, poses)
            return
        k = tuple(key)
        tmpl = self._templates.get(k)
        if tmpl is None:
            parts = []
            for name, n_p, n_q, n_r, n_rq in key[1:]:
                parts.append(
                    '%s:{"error_m":%s,"pos":[%s],"quat":[%s],"ref_pos":%s,"ref_quat":%s}'
                    % (
                        template_literal(self._str(name)),
                        "null" if n_r < 0 else "%r",
                        float_slots(n_p),
                        float_slots(n_q),
                        "null" if n_r < 0 else "[" + float_slots(n_r) + "]",
                        "null" if n_rq < 0 else "[" + float_slots(n_rq) + "]",
                    )
                )
            tmpl = self._templates[k] = '{"frames":{' + ",".join(parts) + "}}"
        self._write_json("/frames", ns, (tmpl % tuple(vals)).encode())

    def _frames_general(self, ns: int, poses: Mapping[str, tuple[Any, Any, Any, Any]]) -> None:
        """``/frames`` with non-finite values (written as null)."""
        parts = []
        for name in sorted(poses):
            pos, quat, ref_pos, ref_quat = poses[name]
            p = floats(pos)
            if ref_pos is None:
                rp = err = "null"
            else:
                r = floats(ref_pos)
                rp, err = json_array(r), json_number(math.dist(p, r))
            parts.append(
                '%s:{"error_m":%s,"pos":%s,"quat":%s,"ref_pos":%s,"ref_quat":%s}'
                % (
                    self._str(name),
                    err,
                    json_array(p),
                    json_array(floats(quat)),
                    rp,
                    json_opt_array(ref_quat),
                )  # fmt: skip
            )
        self._write_json("/frames", ns, ('{"frames":{' + ",".join(parts) + "}}").encode())

    def transforms(self, t: float, parent: str, links: Mapping[str, tuple[Any, Any]]) -> None:
        """``/tf`` (foxglove.FrameTransforms): link -> (pos (3,) m, quat_wxyz (4,)) relative to
        ``parent`` (usually the world); frame ids are URDF link names."""
        ns = time_ns(t)
        tail = ',"parent_frame_id":%s,"rotation":{"w":%%s,"x":%%s,"y":%%s,"z":%%s},' % (
            self._str(parent)
        )
        tail += '"timestamp":{"nsec":%d,"sec":%d},' % (ns % 1_000_000_000, ns // 1_000_000_000)
        tail += '"translation":{"x":%s,"y":%s,"z":%s}}'
        tmpl = '{"child_frame_id":%s' + tail
        parts = []
        for child, (pos, quat) in links.items():
            p = floats(pos)
            q = floats(quat)
            if len(p) != 3 or len(q) != 4:
                raise ValueError(f"/tf {child!r}: pos (3,) and quat (4,) expected")
            w, x, y, z = map(json_number, q)
            parts.append(tmpl % (self._str(child), w, x, y, z, *map(json_number, p)))
        self._write_json("/tf", ns, ('{"transforms":[' + ",".join(parts) + "]}").encode())

    def transforms_xyzquat(
        self, t: float, parent: str, links: Sequence[str], poses: ArrayLike
    ) -> None:
        """``/tf`` as ``transforms``, from ``poses`` (n, 7) = ``x, y, z, qx, qy, qz, qw`` per link
        (Pinocchio's ``SE3ToXYZQUAT`` layout; m, unit quaternion) for the ``links`` (n,) names.
        The same message as ``transforms`` with the same values, in one array (the loop's path:
        ~1 us per link)."""
        X = np.asarray(poses, dtype=float)
        if X.shape != (len(links), 7):
            raise ValueError(f"/tf poses must be ({len(links)}, 7), got {X.shape}")
        if not np.isfinite(X).all():  # rare: the general path writes nulls
            self.transforms(
                t, parent, {n: (r[:3], r[[6, 3, 4, 5]]) for n, r in zip(links, X, strict=True)}
            )
            return
        ns = time_ns(t)
        tmpl = (
            '{"child_frame_id":%%s,"parent_frame_id":%s,"rotation":{"w":%%r,"x":%%r,"y":%%r,'
            '"z":%%r},"timestamp":{"nsec":%d,"sec":%d},"translation":{"x":%%r,"y":%%r,"z":%%r}}'
        ) % (self._str(parent), ns % 1_000_000_000, ns // 1_000_000_000)
        names = self._str
        parts = [
            tmpl % (names(n), qw, qx, qy, qz, x, y, z)
            for n, (x, y, z, qx, qy, qz, qw) in zip(links, X.tolist(), strict=True)
        ]
        self._write_json("/tf", ns, ('{"transforms":[' + ",".join(parts) + "]}").encode())

    def frames_flat(self, t: float, layout: tuple, vals: list[float]) -> None:
        """``frames`` from one flat list (the loop's fast path): ``layout`` is
        ``((name, n_pos, n_quat, n_ref_pos | -1, n_ref_quat | -1), ...)`` in sorted name order
        and ``vals`` each frame's pos, quat_wxyz, ref_pos and ref_quat (those present), in that
        order. Same message as ``frames`` with the dict these give."""
        poses: dict[str, tuple] = {}
        i = 0
        for name, n_p, n_q, n_r, n_rq in layout:
            pos, quat = vals[i : i + n_p], vals[i + n_p : i + n_p + n_q]
            i += n_p + n_q
            ref = None if n_r < 0 else vals[i : i + n_r]
            i += max(n_r, 0)
            rq = None if n_rq < 0 else vals[i : i + n_rq]
            i += max(n_rq, 0)
            poses[name] = (pos, quat, ref, rq)
        if i != len(vals):
            raise ValueError(f"/frames layout holds {i} values, got {len(vals)}")
        self.frames(t, poses)

    def frames_views(
        self, t: float, layout: tuple, views: tuple, refs: tuple, ref_Rs: tuple
    ) -> None:
        """``frames_flat`` from the poses themselves (the loop's path with the C kernels):
        ``views`` ((p (3,), R (3, 3)), ...) in ``layout``'s order, ``refs`` the reference
        positions (3,) or None, ``ref_Rs`` the reference rotations (3, 3) or None; quaternions
        by ``kinteach.native.pack_frames`` (Eigen's), so every writer logs the same bytes."""
        from kinteach import native

        k = native.kernels()
        if k is None:
            raise RuntimeError("frames_views needs the C kernels (use frames or frames_flat)")
        tmp = bytearray()
        n = k.pack_frames(tmp, 0, t, views, refs, ref_Rs)
        vals = list(struct.unpack_from(f"<{n}d", tmp, 8))
        self.frames_flat(vals[0], layout, vals[1:])

    def wrench_flat(
        self, t: float, items: tuple, vals: list[float], n_tau: int, n_f: int, link: str | None
    ) -> None:
        """``wrench`` from one flat list (the loop's fast path): ``items`` is
        ``((frame, label | None, n_force, n_point), ...)``, ``vals`` each applied force and
        point, then ``tau_ext_est`` (``n_tau`` values, -1: None) and ``f_est`` (``n_f``)."""
        applied = []
        i = 0
        for frame, label, n_fo, n_pt in items:
            a = {
                "frame": frame,
                "force": vals[i : i + n_fo],
                "point": vals[i + n_fo : i + n_fo + n_pt],
            }
            if label:
                a["label"] = label
            applied.append(a)
            i += n_fo + n_pt
        tau = None if n_tau < 0 else vals[i : i + n_tau]
        i += max(n_tau, 0)
        f = None if n_f < 0 else vals[i : i + n_f]
        i += max(n_f, 0)
        if i != len(vals):
            raise ValueError(f"/wrench layout holds {i} values, got {len(vals)}")
        self.wrench(t, applied=applied, tau_ext_est=tau, f_est=f, contact_link=link)

    def wrench(
        self,
        t: float,
        *,
        applied: Sequence[Any],
        tau_ext_est: ArrayLike | None,
        f_est: ArrayLike | None,
        contact_link: str | None,
    ) -> None:
        """``/wrench``: applied forces (ground truth; dicts with frame, point (3,) m, force (3,)
        N and optional label, or ``kinteach.teach.AppliedForce``), the estimated external joint
        torque (nv,), the estimated force f_est (3,) N and the detected contact link (the three
        estimates may be None when the run has no estimator)."""
        ns = time_ns(t)
        items, t0, t1, t2 = [], 0.0, 0.0, 0.0
        for a in applied:
            if isinstance(a, Mapping):
                frame, point, force, label = a["frame"], a["point"], a["force"], a.get("label")
            else:
                frame, point, force = a.frame, a.point_offset, a.force
                label = getattr(a, "label", None)
            f = floats(force)
            lab = ',"label":%s' % json_string(label) if label else ""
            items.append(
                '{"force":%s,"frame":%s%s,"point":%s}'
                % (json_array(f), self._str(frame), lab, json_array(floats(point)))
            )
            t0, t1, t2 = t0 + f[0], t1 + f[1], t2 + f[2]
        fe = None if f_est is None else floats(f_est)
        body = (
            '{"applied":[%s],"applied_norm":%s,"applied_total":%s,"contact_link":%s,'
            '"f_est":%s,"f_est_norm":%s,"tau_ext_est":%s}'
        ) % (
            ",".join(items),
            json_number(math.hypot(t0, t1, t2)),
            json_array([t0, t1, t2]),
            json_opt_string(contact_link),
            "null" if fe is None else json_array(fe),
            "null" if fe is None else json_number(math.hypot(*fe)),
            json_opt_array(tau_ext_est),
        )
        self._write_json("/wrench", ns, body.encode())

    def interaction(self, t: float, frame: str, active: bool, force_norm: float) -> None:
        """``/interaction``: the interaction mask of the frame a teacher acts on, and |f| N."""
        body = '{"active":%s,"force_norm":%s,"frame":%s}' % (
            "true" if active else "false",
            json_number(float(force_norm)),
            self._str(frame),
        )
        self._write_json("/interaction", time_ns(t), body.encode())

    def ttc(self, t: float, definition: str, weights: Sequence[float]) -> None:
        """``/ttc``: the desired task definition (e.g. "T2") and the barycentric weights w."""
        self._write("/ttc", t, {"definition": definition, "weights": floats(weights)})

    def tube(
        self,
        t: float,
        frame: str,
        deviation_t: float,
        radius_t: float,
        deviation_r: float | None,
        radius_r: float | None,
    ) -> None:
        """``/tube``: translation deviation and radius (m), rotation ones (rad) or None.

        Formatted from a template (the bytes ``dumps`` gives the same dict: sorted keys, repr
        floats, null for None and non-finite; tests/record checks it): six /tube messages a
        sample on justin19 made ``json.dumps`` the log process's largest single cost."""
        body = '{"deviation_r":%s,"deviation_t":%s,"frame":%s,"radius_r":%s,"radius_t":%s}' % (
            "null" if deviation_r is None else json_number(float(deviation_r)),
            json_number(float(deviation_t)),
            self._str(frame),
            "null" if radius_r is None else json_number(float(radius_r)),
            json_number(float(radius_t)),
        )
        self._write_json("/tube", time_ns(t), body.encode())

    def tubes(self, t: float, rows: Sequence[tuple]) -> None:
        """``tube`` for each ``(frame, deviation_t, radius_t, deviation_r, radius_r)`` row (one
        call for every tube frame of a sample)."""
        for frame, dev_t, rad_t, dev_r, rad_r in rows:
            self.tube(t, frame, dev_t, rad_t, dev_r, rad_r)

    def message(self, topic: str, t: float, payload: Mapping[str, Any]) -> None:
        """Any JSON object on ``topic`` (schema ``kinteach.Generic`` unless the topic is known)."""
        if not topic.startswith("/"):
            raise ValueError(f"topics start with '/', got {topic!r}")
        self._write(topic, t, payload)

    def summary(self, summary: Mapping[str, Any]) -> None:
        """The run summary, stored as the attachment ``summary.json`` at close."""
        self._summary = summary

    def _set_summary_json(self, data: bytes) -> None:
        """The summary as ready JSON bytes (``dumps`` of it, made by a BackgroundRunLogWriter)."""
        self._summary_json = bytes(data)

    def close(self, status: str = "ok") -> None:
        """Finish the file (summary, status record, indexes) and move it into place. Idempotent."""
        if self.closed:
            return
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        self.closed = True
        try:
            if self._summary is not None or self._summary_json is not None:
                data = self._summary_json or dumps(self._summary or {})
                self._mcap.add_attachment(0, self._end_ns, SUMMARY_NAME, "application/json", data)
            self._mcap.add_metadata(
                META_STATUS, {"status": status, "end_time_ns": str(self._end_ns)}
            )
            self._mcap.finish()
            self._out.flush()
        except BaseException:
            self._stack.__exit__(*sys.exc_info())  # removes the temp file
            raise
        self._stack.close()

    def abort(self, error: BaseException | None = None) -> None:
        """Drop the output: nothing is left at a path target (a stream gets no valid end)."""
        if self.closed:
            return
        self.closed = True
        err = error or InputError("run log aborted")
        self._stack.__exit__(type(err), err, err.__traceback__)
