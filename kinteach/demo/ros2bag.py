"""Demonstrations from ROS 2 bags: MCAP files of CDR messages (``ros2 bag record -s mcap``).

mcap-ros2-support decodes the messages; kinteach reads one topic into a ``Demo``:

- ``sensor_msgs/msg/JointState``: a joint-space demonstration, one column per joint
  (``position``, rad or m), in the order of the first message;
- ``geometry_msgs/msg/PoseStamped``: the pose's position, columns ``x, y, z`` (m);
- ``tf2_msgs/msg/TFMessage`` (``/tf``, with ``/tf_static`` if the bag has it): the position of
  ``link`` in the tree's root frame (``--frame ee=LINK``), columns ``x, y, z``, one sample per
  message that moves a transform of the link's chain.

Time is the message header's stamp (the log time where a message has no header), in seconds from
the first sample. Samples with a repeated or earlier stamp are dropped (a recorder's duplicates).
Errors name the bag, the topic and what is available.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError

TYPES = ("sensor_msgs/msg/JointState", "geometry_msgs/msg/PoseStamped", "tf2_msgs/msg/TFMessage")


def is_ros2_bag(path: str | os.PathLike[str]) -> bool:
    """Whether an MCAP file is a ROS 2 bag (profile ``ros2`` or CDR channels)."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            r = make_reader(f)
            header = r.get_header()
            if header.profile == "ros2":
                return True
            summary = r.get_summary()
            chans = [] if summary is None else summary.channels.values()
            return any(c.message_encoding == "cdr" for c in chans)
    except Exception:
        return False


def _topics(path: Path) -> dict[str, str]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None:
        return {}
    return {
        c.topic: summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "?"
        for c in summary.channels.values()
    }


def _stamp(msg, log_time_ns: int) -> int:
    """The header stamp (else the log time) in integer ns (float seconds of an epoch time would
    keep only ~0.1 us)."""
    h = getattr(msg, "header", None)
    st = getattr(h, "stamp", None)
    if st is not None and (st.sec or st.nanosec):
        return int(st.sec) * 10**9 + int(st.nanosec)
    return int(log_time_ns)


def read_ros2_bag(path: str | os.PathLike[str], topic: str, link: str | None = None) -> Demo:
    """The ``Demo`` of one topic of a ROS 2 bag (see the module docstring); ``link`` is needed
    for a TFMessage topic."""
    from mcap_ros2.reader import read_ros2_messages

    p = Path(path)
    topics = _topics(p)
    if topic not in topics:
        listing = ", ".join(f"{k} ({v})" for k, v in sorted(topics.items())) or "(none)"
        raise InputError(f"bag has no topic {topic!r}; topics: {listing}", path=p)
    kind = topics[topic]
    if kind not in TYPES:
        raise InputError(f"topic {topic!r} is {kind}; kinteach reads {', '.join(TYPES)}", path=p)
    if kind == "tf2_msgs/msg/TFMessage" and not link:
        raise InputError(f"topic {topic!r} is a TF tree: name the link (--frame ee=LINK)", path=p)
    wanted = [topic] + (["/tf_static"] if kind.startswith("tf2") and "/tf_static" in topics else [])
    t: list[int] = []  # ns
    rows: list[list[float]] = []
    columns: tuple[str, ...] = ()
    tf: dict[str, tuple[str, np.ndarray]] = {}  # child -> (parent, T_parent_child)
    try:
        for m in read_ros2_messages(str(p), topics=wanted):
            msg = m.ros_msg
            if kind == "sensor_msgs/msg/JointState":
                if not columns:
                    columns = tuple(msg.name)
                idx = {n: i for i, n in enumerate(msg.name)}
                if set(idx) != set(columns) or len(msg.position) != len(msg.name):
                    raise InputError(
                        f"topic {topic!r}: message {len(rows)} names joints "
                        f"{list(msg.name)} (with {len(msg.position)} positions), the first "
                        f"{list(columns)}",
                        path=p,
                    )
                rows.append([float(msg.position[idx[n]]) for n in columns])
                t.append(_stamp(msg, m.log_time_ns))
            elif kind == "geometry_msgs/msg/PoseStamped":
                columns = ("x", "y", "z")
                pos = msg.pose.position
                rows.append([pos.x, pos.y, pos.z])
                t.append(_stamp(msg, m.log_time_ns))
            else:
                columns = ("x", "y", "z")
                moved = False
                chain = set(_chain(tf, link or ""))  # link is set for TF topics (checked)
                for ts in msg.transforms:
                    tf[ts.child_frame_id] = (ts.header.frame_id, _matrix(ts.transform))
                    moved |= ts.child_frame_id in chain or ts.child_frame_id == link
                if m.channel.topic == topic and moved and link in tf:
                    T = _pose_in_root(tf, link)
                    rows.append(T[:3, 3].tolist())
                    t.append(_stamp(msg.transforms[0], m.log_time_ns))
    except InputError:
        raise
    except Exception as e:
        raise InputError(
            f"cannot decode topic {topic!r}: {type(e).__name__}: {e}", path=p
        ) from None
    if kind.startswith("tf2") and not rows:
        raise InputError(
            f"topic {topic!r} never places link {link!r}; frames: {sorted(tf)}", path=p
        )
    ns = np.asarray(t, dtype=np.int64)
    t_s = (ns - (ns[0] if ns.size else 0)).astype(float) * 1e-9  # (T,) s from the first sample
    return _demo(t_s, np.asarray(rows, dtype=float), columns, p)


def _demo(t: np.ndarray, X: np.ndarray, columns: tuple[str, ...], p: Path) -> Demo:
    if t.size < 2:
        raise InputError(f"topic has {t.size} usable message(s); a demonstration needs 2", path=p)
    keep = np.zeros(t.size, dtype=bool)
    last = -np.inf
    for i, ti in enumerate(t):  # strictly increasing stamps: drop repeats and reordered ones
        if ti > last:
            keep[i], last = True, ti
    t, X = t[keep], X[keep]
    return Demo(t=t - t[0], data=X, columns=columns, source=str(p))


def _matrix(tr) -> np.ndarray:
    x, y, z, w = tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w
    n = (x * x + y * y + z * z + w * w) ** 0.5 or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = [tr.translation.x, tr.translation.y, tr.translation.z]
    return T


def _chain(tf: dict[str, tuple[str, np.ndarray]], link: str) -> list[str]:
    out, seen = [], set()
    while link in tf and link not in seen:
        seen.add(link)
        out.append(link)
        link = tf[link][0]
    return out


def _pose_in_root(tf: dict[str, tuple[str, np.ndarray]], link: str) -> np.ndarray:
    T = np.eye(4)
    for child in _chain(tf, link):
        T = tf[child][1] @ T
    return T
