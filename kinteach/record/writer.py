"""Streaming writer of kinteach run logs (MCAP, zstd chunks, JSON messages).

Determinism: timestamps are sim time (ns from 0); JSON is written with sorted keys, compact
separators and Python's shortest round-trip float repr (so a value reads back bit-identical);
the chunk size is fixed; attachments and metadata carry no wall-clock time. The same calls give
the same bytes. Non-finite numbers are written as ``null`` (JSON has no NaN) and read back as NaN.

``RunLogWriter`` is the API; each topic's JSON comes from :mod:`kinteach.record.encode` (string
templates with the bytes ``dumps`` would give), the file from :mod:`kinteach.record.mcapfile`.
Memory stays flat: messages go into one chunk buffer that is compressed and written out when
full; only the small per-chunk indexes stay in memory.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Mapping, Sequence
from types import TracebackType
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

from kinteach.errors import DivergenceError, InputError
from kinteach.record.encode import TopicEncoder
from kinteach.record.format import STATUSES, time_ns
from kinteach.record.jsontext import dumps, floats
from kinteach.record.mcapfile import CHUNK_SIZE, McapFile

__all__ = ["CHUNK_SIZE", "RunLogWriter"]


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
        self._file = McapFile(target, force, metadata)
        self._enc = TopicEncoder()
        self._summary: Mapping[str, Any] | None = None
        self._summary_json: bytes | None = None
        self.closed = False
        if urdf_text is not None:
            self._file.attach(urdf_name, "application/xml", urdf_text.encode("utf-8"), 0)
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
    def _write(self, topic: str, t: float, payload: Mapping[str, Any]) -> None:
        self._write_json(topic, time_ns(t), dumps(payload))

    def _write_json(self, topic: str, ns: int, data: bytes) -> None:
        """One message: ``data`` the JSON bytes, ``ns`` the time (``time_ns``)."""
        if self.closed:
            raise ValueError("run log is closed")
        self._file.add(topic, ns, data)

    # ---- topics ------------------------------------------------------------------------------
    def joint_state(
        self, t: float, names: Sequence[str], q: ArrayLike, qd: ArrayLike, tau: ArrayLike
    ) -> None:
        """``/joint_state``: q (nq,) rad|m, qd (nv,) per s, tau (nv,) commanded N m|N."""
        ns = time_ns(t)
        self._write_json("/joint_state", ns, self._enc.joint_state(names, q, qd, tau))

    def frames(self, t: float, poses: Mapping[str, tuple[Any, Any, Any, Any]]) -> None:
        """``/frames``: name -> (pos (3,) m, quat_wxyz (4,), ref_pos (3,)|None, ref_quat|None),
        world frame; ``error_m`` = |pos - ref_pos| is added."""
        ns = time_ns(t)
        self._write_json("/frames", ns, self._enc.frames(poses))

    def transforms(self, t: float, parent: str, links: Mapping[str, tuple[Any, Any]]) -> None:
        """``/tf`` (foxglove.FrameTransforms): link -> (pos (3,) m, quat_wxyz (4,)) relative to
        ``parent`` (usually the world); frame ids are URDF link names."""
        ns = time_ns(t)
        self._write_json("/tf", ns, self._enc.transforms(ns, parent, links))

    def transforms_xyzquat(
        self, t: float, parent: str, links: Sequence[str], poses: ArrayLike
    ) -> None:
        """``/tf`` as ``transforms``, from ``poses`` (n, 7) = ``x, y, z, qx, qy, qz, qw`` per link
        (Pinocchio's ``SE3ToXYZQUAT`` layout; m, unit quaternion) for the ``links`` (n,) names.
        The same message as ``transforms`` with the same values, in one array (the loop's
        path)."""
        X = np.asarray(poses, dtype=float)
        if X.shape != (len(links), 7):
            raise ValueError(f"/tf poses must be ({len(links)}, 7), got {X.shape}")
        if not np.isfinite(X).all():  # rare: the general path writes nulls
            self.transforms(
                t, parent, {n: (r[:3], r[[6, 3, 4, 5]]) for n, r in zip(links, X, strict=True)}
            )
            return
        ns = time_ns(t)
        self._write_json("/tf", ns, self._enc.transforms_xyzquat(ns, parent, links, X.tolist()))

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
        self._write_json("/wrench", ns, self._enc.wrench(applied, tau_ext_est, f_est, contact_link))

    def interaction(self, t: float, frame: str, active: bool, force_norm: float) -> None:
        """``/interaction``: the interaction mask of the frame a teacher acts on, and |f| N."""
        body = self._enc.interaction(frame, active, force_norm)
        self._write_json("/interaction", time_ns(t), body)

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
        """``/tube``: translation deviation and radius (m), rotation ones (rad) or None."""
        body = self._enc.tube(frame, deviation_t, radius_t, deviation_r, radius_r)
        self._write_json("/tube", time_ns(t), body)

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
        data = self._summary_json
        try:
            if data is None and self._summary is not None:
                data = dumps(self._summary)
        except BaseException as e:
            self._file.drop(e)  # no output
            raise
        self._file.finish(status, data)

    def abort(self, error: BaseException | None = None) -> None:
        """Drop the output: nothing is left at a path target (a stream gets no valid end)."""
        if self.closed:
            return
        self.closed = True
        self._file.drop(error or InputError("run log aborted"))
