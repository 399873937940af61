"""Reading kinteach run logs: metadata, status, summary, and topics as numpy series."""

from __future__ import annotations

import io
import json
import math
import os
import sys
from collections.abc import Iterator
from typing import Any, BinaryIO

import numpy as np

from kinteach.errors import InputError
from kinteach.record.format import FORMAT, META_RUN, META_STATUS, SUMMARY_NAME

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
    def open(cls, path: str | os.PathLike[str]) -> RunLog:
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

    def _stream(self) -> BinaryIO:
        if self._data is not None:
            return io.BytesIO(self._data)
        return open(self.path, "rb")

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
