"""Streaming writer of kinteach run logs (MCAP, zstd chunks, JSON messages).

Determinism: timestamps are sim time (ns from 0); JSON is written with sorted keys, compact
separators and Python's shortest round-trip float repr (so a value reads back bit-identical);
the chunk size is fixed; attachments and metadata carry no wall-clock time. The same calls give
the same bytes. Non-finite numbers are written as ``null`` (JSON has no NaN) and read back as NaN.

Memory stays flat: messages go into one chunk buffer (``CHUNK_SIZE`` bytes, uncompressed) that
is compressed and written out when full; only the small per-chunk indexes stay in memory.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

import numpy as np

from kinteach import __version__
from kinteach.errors import DivergenceError, InputError
from kinteach.fileio import atomic_output
from kinteach.record.schemas import GENERIC, TOPIC_SCHEMAS, schema_bytes

FORMAT = "kinteach.runlog"
FORMAT_VERSION = "1.0"
CHUNK_SIZE = 1 << 20  # bytes of uncompressed messages per chunk (fixed: part of determinism)
STATUSES = ("ok", "interrupted", "diverged", "failed")
META_RUN = "kinteach"  # metadata record written at the start: format, version, user metadata
META_STATUS = "kinteach.status"  # metadata record written at close: status, end time
SUMMARY_NAME = "summary.json"

_encode = json.JSONEncoder(
    sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False
).encode


def finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value


def dumps(payload: Mapping[str, Any]) -> bytes:
    """Deterministic compact JSON bytes (sorted keys, repr floats, NaN/inf -> null)."""
    try:
        return _encode(payload).encode("utf-8")
    except ValueError:  # a NaN or inf somewhere: the slow path
        return _encode(finite(payload)).encode("utf-8")


def _floats(x: Any) -> list[float]:
    """A flat list of Python floats from an array-like."""
    return np.asarray(x, dtype=float).ravel().tolist()


def _opt_floats(x: Any) -> list[float] | None:
    return None if x is None else _floats(x)


def _opt_float(x: Any) -> float | None:
    return None if x is None else float(x)


def time_ns(t: float) -> int:
    """Sim time t (s, finite, >= 0) as integer nanoseconds."""
    if not (t >= 0.0 and math.isfinite(t)):
        raise ValueError(f"log time must be a finite number of seconds >= 0, got {t}")
    return round(t * 1e9)


class _CountingWriter:
    """Forwards writes and counts bytes, so ``tell()`` works on pipes (mcap's writer calls it)."""

    def __init__(self, raw: BinaryIO) -> None:
        self._raw = raw
        self._n = 0

    def write(self, data: bytes) -> int:
        self._raw.write(data)
        self._n += len(data)
        return len(data)

    def tell(self) -> int:
        return self._n

    def flush(self) -> None:
        self._raw.flush()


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

    An exception inside ``with`` still finishes the file, with status ``"diverged"`` for a
    DivergenceError and ``"interrupted"`` otherwise (KeyboardInterrupt included), and re-raises;
    an InputError instead drops the file (bad input leaves no output, DESIGN.md 3.1).
    """

    def __init__(
        self,
        target: str | Path | BinaryIO,
        *,
        force: bool = False,
        metadata: Mapping[str, str] = {},  # noqa: B006 - read only
        urdf_text: str | None = None,
        urdf_name: str = "robot.urdf",
    ) -> None:
        from mcap.writer import CompressionType, Writer

        self._stack = contextlib.ExitStack()
        if isinstance(target, str | os.PathLike):
            stream = self._stack.enter_context(atomic_output(target, force=force, mode="wb"))
        else:
            stream = target
        self._out = _CountingWriter(stream)
        self._mcap = Writer(self._out, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"kinteach {__version__}")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._summary: Mapping[str, Any] | None = None
        self._end_ns = 0
        self.closed = False
        meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "kinteach_version": __version__}
        for k, v in metadata.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ValueError(f"run-log metadata must map str to str; {k!r}: {v!r}")
            if k in meta:
                raise ValueError(f"run-log metadata key {k!r} is reserved")
        self._mcap.add_metadata(META_RUN, {**meta, **dict(sorted(metadata.items()))})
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
        elif isinstance(exc, InputError):  # bad input: exit 2 leaves no output (DESIGN 3.1)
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
        if self.closed:
            raise ValueError("run log is closed")
        ns = time_ns(t)
        self._end_ns = max(self._end_ns, ns)
        self._mcap.add_message(self._channel(topic), ns, dumps(payload), ns)

    # ---- topics ------------------------------------------------------------------------------
    def joint_state(self, t: float, names: Sequence[str], q: Any, qd: Any, tau: Any) -> None:
        """``/joint_state``: q (nq,) rad|m, qd (nv,) per s, tau (nv,) commanded N m|N."""
        self._write(
            "/joint_state",
            t,
            {"names": list(names), "q": _floats(q), "qd": _floats(qd), "tau": _floats(tau)},
        )

    def frames(self, t: float, poses: Mapping[str, tuple[Any, Any, Any, Any]]) -> None:
        """``/frames``: name -> (pos (3,) m, quat_wxyz (4,), ref_pos (3,)|None, ref_quat|None),
        world frame; ``error_m`` = |pos - ref_pos| is added."""
        out = {}
        for name, (pos, quat, ref_pos, ref_quat) in poses.items():
            p, rp = _floats(pos), _opt_floats(ref_pos)
            err = None if rp is None else math.dist(p, rp)
            out[name] = {
                "pos": p,
                "quat": _floats(quat),
                "ref_pos": rp,
                "ref_quat": _opt_floats(ref_quat),
                "error_m": err,
            }
        self._write("/frames", t, {"frames": out})

    def transforms(self, t: float, parent: str, links: Mapping[str, tuple[Any, Any]]) -> None:
        """``/tf`` (foxglove.FrameTransforms): link -> (pos (3,) m, quat_wxyz (4,)) relative to
        ``parent`` (usually the world); frame ids are URDF link names."""
        ns = time_ns(t)
        stamp = {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
        tfs = []
        for child, (pos, quat) in links.items():
            p, (w, x, y, z) = _floats(pos), _floats(quat)
            tfs.append(
                {
                    "timestamp": stamp,
                    "parent_frame_id": parent,
                    "child_frame_id": child,
                    "translation": {"x": p[0], "y": p[1], "z": p[2]},
                    "rotation": {"x": x, "y": y, "z": z, "w": w},
                }
            )
        self._write("/tf", t, {"transforms": tfs})

    def wrench(
        self,
        t: float,
        *,
        applied: Sequence[Any],
        tau_ext_est: Any,
        f_est: Any,
        contact_link: str | None,
    ) -> None:
        """``/wrench``: applied forces (ground truth; dicts with frame, point (3,) m, force (3,)
        N and optional label, or ``kinteach.teach.AppliedForce``), the estimated external joint
        torque (nv,), the estimated force f_est (3,) N and the detected contact link (the three
        estimates may be None when the run has no estimator)."""
        items, total = [], [0.0, 0.0, 0.0]
        for a in applied:
            if isinstance(a, Mapping):
                frame, point, force, label = a["frame"], a["point"], a["force"], a.get("label")
            else:
                frame, point, force = a.frame, a.point_offset, a.force
                label = getattr(a, "label", None)
            f = _floats(force)
            item = {"frame": frame, "point": _floats(point), "force": f}
            if label:
                item["label"] = label
            items.append(item)
            total = [total[0] + f[0], total[1] + f[1], total[2] + f[2]]
        fe = _opt_floats(f_est)
        self._write(
            "/wrench",
            t,
            {
                "applied": items,
                "applied_total": total,
                "applied_norm": math.hypot(*total),
                "tau_ext_est": _opt_floats(tau_ext_est),
                "f_est": fe,
                "f_est_norm": None if fe is None else math.hypot(*fe),
                "contact_link": contact_link,
            },
        )

    def interaction(self, t: float, frame: str, active: bool, force_norm: float) -> None:
        """``/interaction``: the interaction mask of the frame a teacher acts on, and |f| N."""
        self._write(
            "/interaction",
            t,
            {"frame": frame, "active": bool(active), "force_norm": float(force_norm)},
        )

    def ttc(self, t: float, definition: str, weights: Sequence[float]) -> None:
        """``/ttc``: the desired task definition (e.g. "T2") and the barycentric weights w."""
        self._write("/ttc", t, {"definition": definition, "weights": _floats(weights)})

    def tube(
        self,
        t: float,
        frame: str,
        deviation_t: float,
        radius_t: float,
        deviation_r: float | None,
        radius_r: float | None,
    ) -> None:
        """``/tube``: translation deviation and radius (m), rotation ones (rad) or None."""
        self._write(
            "/tube",
            t,
            {
                "frame": frame,
                "deviation_t": float(deviation_t),
                "radius_t": float(radius_t),
                "deviation_r": _opt_float(deviation_r),
                "radius_r": _opt_float(radius_r),
            },
        )

    def message(self, topic: str, t: float, payload: Mapping[str, Any]) -> None:
        """Any JSON object on ``topic`` (schema ``kinteach.Generic`` unless the topic is known)."""
        if not topic.startswith("/"):
            raise ValueError(f"topics start with '/', got {topic!r}")
        self._write(topic, t, payload)

    def summary(self, summary: Mapping[str, Any]) -> None:
        """The run summary, stored as the attachment ``summary.json`` at close."""
        self._summary = summary

    def close(self, status: str = "ok") -> None:
        """Finish the file (summary, status record, indexes) and move it into place. Idempotent."""
        if self.closed:
            return
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        self.closed = True
        try:
            if self._summary is not None:
                data = dumps(self._summary)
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
