"""Writing a recorded-style ROS 2 bag (MCAP, CDR) of joint states, as ``ros2 bag record``
would on a real robot: ``/joint_states`` as ``sensor_msgs/msg/JointState``.

kinteach uses it to turn its own runs into bags for tests and the README's example; the message
definitions below are ROS 2's (Humble and later), with their dependencies in the ``=====``
concatenated form ``ros2 bag`` stores as the schema.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

_HEADER = """builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec"""

JOINT_STATE_MSGDEF = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n"
    "================================================================================\n"
    "MSG: std_msgs/Header\n" + _HEADER
)


def write_joint_states_bag(
    path: str | os.PathLike[str],
    t: np.ndarray,
    names: Sequence[str],
    Q: np.ndarray,
    Qd: np.ndarray | None = None,
    tau: np.ndarray | None = None,
    *,
    topic: str = "/joint_states",
    t0_ns: int = 1_700_000_000_000_000_000,
) -> None:
    """Write joint positions ``Q`` (T, n) [rad] (velocities, efforts optional) at times ``t``
    (T,) [s] as a ROS 2 bag at ``path``; stamps start at ``t0_ns`` (a fixed epoch, so the same
    inputs give the same file)."""
    from mcap_ros2.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        schema = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_MSGDEF)
        for k, tk in enumerate(np.asarray(t, dtype=float)):
            ns = t0_ns + int(round(tk * 1e9))
            msg = {
                "header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": ""},
                "name": list(names),
                "position": [float(v) for v in Q[k]],
                "velocity": [] if Qd is None else [float(v) for v in Qd[k]],
                "effort": [] if tau is None else [float(v) for v in tau[k]],
            }
            w.write_message(topic, schema, msg, log_time=ns, publish_time=ns, sequence=k)
        w.finish()
