"""Joint-space demonstrations as a frame's Cartesian demonstration, by forward kinematics.

A demonstration recorded as joint positions (a ROS 2 ``/joint_states`` topic, a CSV with joint
columns) becomes the trajectory of one robot frame: ``p(t) = FK_frame(q(t))`` (world frame, m),
columns ``x, y, z``, the interaction mask kept. Every actuated joint of the robot must be a
column (joints the robot locks or does not have are ignored).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError


def frame_demo(demo: Demo, robot: Any, frame: str) -> Demo:
    """``demo`` (joint columns, rad or m) as frame ``frame``'s positions (T, 3) [m]."""
    import pinocchio as pin

    missing = [j for j in robot.joint_names if j not in demo.columns]
    if missing:
        raise InputError(
            f"joint-space demo lacks joints {missing} of robot {robot.name!r} "
            f"(columns: {', '.join(demo.columns)})",
            path=demo.source,
        )
    model, data = robot.pinocchio()
    fid = robot.frame_id(model, frame)
    Q = demo.select(tuple(robot.joint_names)).data  # (T, nq)
    P = np.empty((Q.shape[0], 3))
    for k, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, q)
        P[k] = data.oMf[fid].translation
    return Demo(t=demo.t, data=P, columns=("x", "y", "z"), source=demo.source, mask=demo.mask)
