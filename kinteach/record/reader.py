"""Reading kinteach run logs: metadata, status, summary, and topics as numpy series."""

from __future__ import annotations

import io
import json
import math
import os
import struct
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.demo import Demo
from kinteach.errors import InputError
from kinteach.record.writer import FORMAT, META_RUN, META_STATUS, SUMMARY_NAME

MCAP_MAGIC = b"\x89MCAP0\r\n"
MAX_STDIN_BYTES = 512 << 20  # a run log piped to ``inspect -``
POSE_COLUMNS = {
    "x": ("pos", 0),
    "y": ("pos", 1),
    "z": ("pos", 2),
    "qw": ("quat", 0),
    "qx": ("quat", 1),
    "qy": ("quat", 2),
    "qz": ("quat", 3),
}


class RunLogWarning(UserWarning):
    """A run log read as a demonstration is incomplete: truncated (no end) or interrupted.

    Attributes: ``path``, ``truncated`` (no end record) and ``status``."""

    def __init__(self, path: str, status: str, truncated: bool, samples: int) -> None:
        self.path, self.status, self.truncated = path, status, truncated
        what = "is truncated (the writer was killed)" if truncated else f"is {status}"
        super().__init__(f"{path}: run log {what}; using its {samples} complete samples")


def warn_if_incomplete(log: RunLog, samples: int) -> None:
    """Warn (``RunLogWarning``) when ``log`` is truncated or was interrupted."""
    import warnings

    if log.truncated or log.status in ("truncated", "interrupted"):
        warnings.warn(RunLogWarning(log.path, log.status, log.truncated, samples), stacklevel=3)


class RunLog:
    """A run log opened for reading (the file is reopened per query, no handle is kept).

    Attributes:
        path: the file.
        metadata: the ``kinteach`` metadata record (format, versions, robot, frame, config, ...).
        status: "ok" | "interrupted" | "diverged" | "failed", or "truncated" when the file has
            no end (a killed writer; the complete chunks are still read).
        truncated: True when the file has no end (then status is "truncated").
        summary: the run summary (``summary.json``) or None.
        urdf_text: the attached URDF or None.
        end_time: the last message time, s.
    """

    def __init__(self, path: str, data: bytes | None) -> None:
        self.path = path
        self._data = data  # the whole file when read from stdin
        self.metadata: dict[str, str] = {}
        self.status = "truncated"
        self.end_time = 0.0
        self.summary: dict[str, Any] | None = None
        self.urdf_text: str | None = None
        self.truncated = False
        self._counts: dict[str, int] | None = None
        self._cache: dict[str, tuple[np.ndarray, list[dict[str, Any]]]] = {}

    # ---- opening -----------------------------------------------------------------------------
    @classmethod
    def open(cls, path: str | Path) -> RunLog:
        """Open ``path`` (``"-"``: stdin, at most ``MAX_STDIN_BYTES``), reading every record
        once with its CRCs checked and its sizes bounded (:mod:`kinteach.record.scan`).

        Raises InputError for a missing, non-MCAP, corrupt or non-kinteach file, naming it and,
        when corrupt, the first bad record. A truncated file (a killed writer) opens with
        ``truncated`` True and status "truncated": its complete records are read."""
        p = str(path)
        data = None
        if p != "-":
            from kinteach.limits import check_regular

            check_regular(p, "run log")
        else:
            data = sys.stdin.buffer.read(MAX_STDIN_BYTES + 1)
            if len(data) > MAX_STDIN_BYTES:
                raise InputError(
                    f"a run log on stdin is limited to {MAX_STDIN_BYTES} bytes", path=p
                )
        log = cls(p, data)
        try:
            log._load()
        except OSError as e:
            raise InputError(f"cannot read: {e.strerror or e}", path=p) from e
        except (EOFError, ValueError, KeyError, UnicodeDecodeError, MemoryError) as e:
            what = f"corrupt run log: {type(e).__name__}: {e}".splitlines()[0][:200]
            raise InputError(what, path=p) from e
        if log.metadata.get("format") != FORMAT:
            raise InputError(
                "is an MCAP file but not a kinteach run log (no 'kinteach' metadata record)", path=p
            )
        major = log.metadata.get("format_version", "0").split(".")[0]
        if major != "1":
            raise InputError(
                f"unsupported run-log format_version "
                f"{log.metadata.get('format_version')!r}; this kinteach reads 1.x",
                path=p,
            )
        return log

    def _stream(self) -> io.BufferedIOBase:
        if self._data is not None:
            return io.BytesIO(self._data)
        return open(self.path, "rb")  # noqa: SIM115 - used as a context manager by callers

    def _load(self) -> None:
        """One validated pass: metadata, attachments, status and the message counts."""
        from mcap.records import Attachment, Channel, Message, Metadata

        topics: dict[int, str] = {}
        counts: dict[str, int] = {}
        end_ns = 0
        for rec in self._records():
            if isinstance(rec, Message):
                t = topics.get(rec.channel_id)
                if t is None:
                    raise InputError(
                        f"corrupt run log: a message of unknown channel {rec.channel_id}",
                        path=self.path,
                    )
                counts[t] = counts.get(t, 0) + 1
                end_ns = max(end_ns, rec.log_time)
            elif isinstance(rec, Channel):
                topics[rec.id] = rec.topic
                counts.setdefault(rec.topic, 0)
            elif isinstance(rec, Metadata):
                self._metadata_record(rec.name, rec.metadata)
            elif isinstance(rec, Attachment):
                self._attachment(rec.name, rec.data)
        self._counts = counts
        if self.status == "truncated" or not self.end_time:
            self.end_time = end_ns * 1e-9
        if self.truncated:
            self.status = "truncated"

    def _records(self) -> Iterator[Any]:
        """Records of the file in order, validated (:func:`kinteach.record.scan.scan_records`);
        sets ``truncated`` when the file ends early (what came before stands)."""
        from kinteach.record.scan import ScanResult, scan_records

        result = ScanResult()
        with self._stream() as f:
            size = len(self._data) if self._data is not None else os.fstat(f.fileno()).st_size
            yield from scan_records(f, size, self.path, result)
        self.truncated = result.truncated

    def _metadata_record(self, name: str, data: dict[str, str]) -> None:
        if name == META_RUN:
            self.metadata = dict(data)
        elif name == META_STATUS:
            self.status = data.get("status", "truncated")
            self.end_time = int(data.get("end_time_ns", "0")) * 1e-9

    def _attachment(self, name: str, data: bytes) -> None:
        if name == SUMMARY_NAME:
            self.summary = json.loads(data)
        elif name.endswith(".urdf"):
            self.urdf_text = data.decode("utf-8")

    # ---- messages ----------------------------------------------------------------------------
    def topic_counts(self) -> dict[str, int]:
        """topic -> number of messages."""
        if self._counts is None:
            from mcap.records import Channel, Message

            topics: dict[int, str] = {}
            counts: dict[str, int] = {}
            for rec in self._records():
                if isinstance(rec, Channel):
                    topics[rec.id] = rec.topic
                elif isinstance(rec, Message):
                    t = topics[rec.channel_id]
                    counts[t] = counts.get(t, 0) + 1
            self._counts = counts
        return dict(sorted(self._counts.items()))

    def topics(self) -> list[str]:
        """The topics that hold messages, sorted."""
        return [t for t, n in self.topic_counts().items() if n > 0]

    def messages(self, topic: str) -> tuple[np.ndarray, list[dict[str, Any]]]:
        """(t (T,) s, decoded payloads) of ``topic`` in time order; InputError if absent."""
        if topic in self._cache:
            return self._cache[topic]
        if topic not in self.topic_counts():
            raise InputError(
                f"has no topic {topic!r}; topics: {', '.join(self.topics()) or '(none)'}",
                path=self.path,
            )
        from mcap.records import Channel, Message

        times: list[int] = []
        payloads: list[dict[str, Any]] = []
        ids: set[int] = set()
        for rec in self._records():
            if isinstance(rec, Channel) and rec.topic == topic:
                ids.add(rec.id)
            elif isinstance(rec, Message) and rec.channel_id in ids:
                times.append(rec.log_time)
                payloads.append(json.loads(rec.data))
        t_ns = np.array(times, dtype=np.int64)
        order = np.argsort(t_ns, kind="stable")
        if np.any(order != np.arange(len(order))):
            payloads = [payloads[i] for i in order]
            t_ns = t_ns[order]
        out = (t_ns * 1e-9, payloads)
        self._cache[topic] = out
        return out

    def series(self, topic: str, **match: Any) -> dict[str, np.ndarray]:
        """The topic as columns: ``t`` (T,) s plus one array per field, nested keys joined by
        "." (``frames.ee.pos``). Numbers -> float (T,) (null -> NaN), booleans -> bool (T,),
        equal-length number lists -> (T, n), anything else -> object (T,). ``match`` keeps only
        messages whose fields equal the given values (``series("/tube", frame="r_hand")``)."""
        t, msgs = self.messages(topic)
        if match:
            keep = [i for i, m in enumerate(msgs) if all(m.get(k) == v for k, v in match.items())]
            t, msgs = t[keep], [msgs[i] for i in keep]
        flat = [_flatten(m) for m in msgs]
        keys = sorted({k for f in flat for k in f})
        out = {"t": t}
        for k in keys:
            out[k] = _column([f.get(k) for f in flat])
        return out

    def frame_names(self) -> list[str]:
        """The named frames in ``/frames``."""
        if "/frames" not in self.topic_counts():
            return []
        _, msgs = self.messages("/frames")
        return sorted({name for m in msgs for name in m["frames"]})

    def frame_trajectory(self, frame: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t (T,) s, pos (T, 3) m, ref_pos (T, 3) m, NaN where no reference) of a named frame,
        over the steps that logged it."""
        pos, ref = self._pose_columns(frame, "pos"), self._pose_columns(frame, "ref_pos")
        return pos[0], pos[1], ref[1]

    def _pose_columns(self, frame: str, field: str) -> tuple[np.ndarray, np.ndarray]:
        names = self.frame_names()
        if frame not in names:
            raise InputError(
                f"has no frame {frame!r} in /frames; frames: {', '.join(names) or '(none)'}",
                path=self.path,
            )
        t, msgs = self.messages("/frames")
        n = 4 if "quat" in field else 3
        rows, ts = [], []
        for ti, m in zip(t, msgs, strict=True):
            pose = m["frames"].get(frame)
            if pose is not None:
                v = pose.get(field)
                rows.append([math.nan] * n if v is None else [_num(x) for x in v])
                ts.append(ti)
        return np.array(ts, dtype=float), np.array(rows, dtype=float).reshape(-1, n)

    def interaction_mask(self, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(t (T,) s, mask (T,) bool) from ``/interaction``: at each logged time, True if the
        teacher interacts with ``frame`` (None: with any frame). Empty when nothing was logged."""
        if "/interaction" not in self.topic_counts():
            return np.zeros(0), np.zeros(0, dtype=bool)
        t, msgs = self.messages("/interaction")
        by_t: dict[float, bool] = {}
        for ti, m in zip(t.tolist(), msgs, strict=True):
            if frame is None or m["frame"] == frame:
                by_t[ti] = by_t.get(ti, False) or bool(m["active"])
        ts = np.array(sorted(by_t), dtype=float)
        return ts, np.array([by_t[x] for x in ts.tolist()], dtype=bool)


def _num(x: Any) -> float:
    return math.nan if x is None else float(x)


def _flatten(m: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in m.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _is_num(x: Any) -> bool:
    return x is None or (isinstance(x, int | float) and not isinstance(x, bool))


def _column(values: list[Any]) -> np.ndarray:
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present) and len(present) == len(values):
        return np.array(values, dtype=bool)
    if all(_is_num(v) for v in values):
        return np.array([_num(v) for v in values], dtype=float)
    if all(v is None or (isinstance(v, list) and all(_is_num(x) for x in v)) for v in values):
        lengths = {len(v) for v in present}
        if len(lengths) == 1:
            (n,) = lengths
            rows = [[math.nan] * n if v is None else [_num(x) for x in v] for v in values]
            return np.array(rows, dtype=float).reshape(len(values), n)
    col = np.empty(len(values), dtype=object)
    col[:] = values
    return col


def read_run_demo(
    path: str | Path,
    frame: str | None = None,
    columns: Sequence[str] = ("x", "y", "z"),
    *,
    interaction_frame: str | None = None,
    primitive: Any = None,
) -> Demo:
    """A run's motion of one frame as a Demo, with the interaction mask (for learn/refine).

    Args:
        path: the run log.
        frame: the named frame; default: the run's primitive frame (metadata ``frame``), else
            ``ee`` when logged.
        columns: from x, y, z (position, m) and qw, qx, qy, qz (orientation).
        interaction_frame: whose interaction makes the mask; None: any frame's. The mask holds
            the last logged interaction state at each sample (False before the first).
        primitive: a ``Primitive`` whose dims name frames (``<frame>.x``, ``<frame>.rx``, ...):
            then ``frame`` and ``columns`` are ignored and the demo holds exactly the primitive's
            dims, every frame's position and rotation vector, as :func:`read_run_frames_demo`
            reads them. A plain ``x, y, z`` primitive reads its ``frame``'s position.
    """
    if primitive is not None:
        from kinteach.primitive.frames import is_multiframe

        if is_multiframe(primitive):
            return read_run_frames_demo(path, primitive, interaction_frame=interaction_frame)
        frame = frame or getattr(primitive, "frame", None)
    log = RunLog.open(path)
    _check_samples(log)
    try:
        demo = _run_demo(log, frame, columns, interaction_frame)
        warn_if_incomplete(log, demo.t.size)
        return demo
    except (KeyError, TypeError, AttributeError, IndexError, ValueError, struct.error) as e:
        # the records decoded but do not hold what a kinteach run log writes: corrupt
        raise InputError(
            f"corrupt run log ({type(e).__name__}: {e})".splitlines()[0], path=log.path
        ) from e


def _check_samples(log: RunLog) -> None:
    """A demo from a log holds at most ``limits.MAX_DEMO_SAMPLES`` samples."""
    from kinteach.limits import MAX_DEMO_SAMPLES, check_count

    check_count(log.topic_counts().get("/frames", 0), MAX_DEMO_SAMPLES, "samples in /frames",
                log.path)  # fmt: skip


def _run_demo(
    log: RunLog, frame: str | None, columns: Sequence[str], interaction_frame: str | None
) -> Demo:
    if frame is None:
        frame = log.metadata.get("frame") or ("ee" if "ee" in log.frame_names() else None)
        if frame is None:
            raise InputError(
                f"names no primitive frame; pick one of: {', '.join(log.frame_names())}",
                path=log.path,
            )
    bad = [c for c in columns if c not in POSE_COLUMNS]
    if bad:
        raise InputError(
            f"unknown column {bad[0]!r} for a run log; allowed: {', '.join(POSE_COLUMNS)}",
            path=log.path,
        )
    fields = {POSE_COLUMNS[c][0] for c in columns}
    cols = {f: log._pose_columns(frame, f) for f in fields}
    t = next(iter(cols.values()))[0]
    data = np.stack([cols[POSE_COLUMNS[c][0]][1][:, POSE_COLUMNS[c][1]] for c in columns], axis=1)
    return Demo(t, data, tuple(columns), source=log.path, mask=_mask_at(log, t, interaction_frame))


def read_run_frames_demo(
    path: str | Path,
    primitive: Any,
    *,
    interaction_frame: str | None = None,
    references: Mapping[str, np.ndarray] | None = None,
) -> Demo:
    """A run's motion of every frame of a multi-frame ``primitive`` as a Demo of its dims.

    Columns: the primitive's dims in its order (``kinteach.primitive.frames``):
    ``<frame>.x/y/z`` = the logged world position (m), ``<frame>.rx/ry/rz`` = the rotation
    vector ``vee(log(R_0^T R))`` of the logged orientation (rad), unwrapped along the run, with
    the same ``R_0`` as the primitive: ``references[frame]`` if given, else the one the
    primitive records (``orientation_reference``), else the frame's orientation at the robot's
    home configuration (the robot named by the log's metadata, loaded with the run's frame map).

    Mask: True where the teacher interacted with ``interaction_frame``; None (default): with
    any frame, i.e. the union of the per-frame interaction masks (the last logged state at each
    sample, False before the first), which ``refine`` turns into the correction window.

    Raises InputError (naming the file) when a frame of the primitive is not in ``/frames`` or
    the home orientations are needed but the robot cannot be loaded.
    """
    from kinteach.primitive.frames import split_frames

    parts = split_frames(primitive)
    log = RunLog.open(path)
    _check_samples(log)
    try:
        t, cols = _frames_columns(log, primitive, parts, references)
    except (KeyError, TypeError, AttributeError, IndexError, ValueError, struct.error) as e:
        raise InputError(
            f"corrupt run log ({type(e).__name__}: {e})".splitlines()[0], path=log.path
        ) from e
    dims = tuple(primitive.dims)
    data = np.empty((t.size, len(dims)))  # (T, D)
    for frame, (pos_idx, rot_idx) in parts.items():
        for idx, kind in ((pos_idx, "pos"), (rot_idx, "rot")):
            if idx is not None:
                data[:, list(idx)] = cols[frame, kind]
    warn_if_incomplete(log, t.size)
    return Demo(t, data, dims, source=log.path, mask=_mask_at(log, t, interaction_frame))


def _mask_at(log: RunLog, t: np.ndarray, interaction_frame: str | None) -> np.ndarray:
    """The interaction mask (T,) at times ``t``: the last logged state, False before it."""
    tm, mm = log.interaction_mask(interaction_frame)
    idx = np.searchsorted(tm, t, side="right") - 1
    mask = np.where(idx >= 0, mm[np.clip(idx, 0, None)] if len(mm) else False, False)
    return mask.astype(bool)


def _frames_columns(
    log: RunLog,
    primitive: Any,
    parts: Mapping[str, tuple[Any, Any]],
    references: Mapping[str, np.ndarray] | None,
) -> tuple[np.ndarray, dict[tuple[str, str], np.ndarray]]:
    from kinteach.primitive.frames import orientation_reference, rotation_vectors

    rot_frames = [f for f, (_p, r) in parts.items() if r is not None]
    R0 = {f: np.asarray(R, dtype=float) for f, R in (references or {}).items()}
    refs = (getattr(primitive, "provenance", None) or {}).get("orientation_reference") or {}
    need_home = [f for f in rot_frames if f not in R0 and f not in refs]
    home = _home_orientations(log, need_home) if need_home else {}
    t = None
    out: dict[tuple[str, str], np.ndarray] = {}
    for frame, (pos_idx, rot_idx) in parts.items():
        if pos_idx is not None:
            tf, P = log._pose_columns(frame, "pos")  # (T,), (T, 3)
            t = tf if t is None else t
            out[frame, "pos"] = P
        if rot_idx is not None:
            tf, Qwxyz = log._pose_columns(frame, "quat")  # (T, 4)
            t = tf if t is None else t
            R0f = R0.get(frame)
            if R0f is None:
                R0f = orientation_reference(primitive, frame, home.get(frame))
            out[frame, "rot"] = rotation_vectors(_quat_matrices(Qwxyz), R0f)
    assert t is not None  # split_frames gave at least one frame (else not multi-frame)
    for key, v in out.items():
        if v.shape[0] != t.size:
            raise InputError(
                f"frame {key[0]!r} is logged at {v.shape[0]} samples, others at {t.size}",
                path=log.path,
            )
    return t, out


def _quat_matrices(Q: np.ndarray) -> np.ndarray:
    """Rotation matrices (T, 3, 3) of unit quaternions (T, 4) wxyz (normalized first)."""
    from scipy.spatial.transform import Rotation

    if not np.all(np.isfinite(Q)):
        raise ValueError("orientation with NaN")
    return Rotation.from_quat(Q[:, [1, 2, 3, 0]]).as_matrix()


def _home_orientations(log: RunLog, frames: Sequence[str]) -> dict[str, np.ndarray]:
    """World orientation (3, 3) of ``frames`` at the home of the log's robot."""
    from kinteach.primitive.frames import home_orientations
    from kinteach.robot import load_robot

    name = log.metadata.get("robot", "")
    try:
        config = json.loads(log.metadata.get("config") or "{}")
        frame_map = config.get("frames") or None
        robot = load_robot(name, frames=frame_map)
    except (InputError, ValueError, TypeError) as e:
        raise InputError(
            f"the primitive records no orientation_reference and the run's robot {name!r} "
            f"cannot be loaded for its home orientations ({e})",
            path=log.path,
        ) from None
    return home_orientations(robot, list(frames))
