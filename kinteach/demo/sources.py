"""Demonstrations as ``learn`` and ``refine`` take them: files, ROS 2 bag topics, joint or frame
space.

``--frame NAME=LINK`` names the frame the primitive drives (NAME) and the link whose position a
bag's ``/tf`` topic gives (LINK). ``--robot R``: joint-space demos become frame NAME's
Cartesian positions by R's forward kinematics (``kinteach.demo.fk``); without it they stay
joint-space.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from kinteach.demo.types import Demo
from kinteach.errors import InputError


def split_frame(frame: str) -> tuple[str, str | None]:
    """``"ee=tool0"`` -> ("ee", "tool0"); ``"ee"`` -> ("ee", None)."""
    name, sep, link = frame.partition("=")
    if sep and (not name or not link):
        raise InputError(f"--frame expects NAME or NAME=LINK, got {frame!r}")
    return name, (link or None)


def columns_frame(columns: Sequence[str]) -> str | None:
    """``F`` when ``columns`` are exactly ``F.x, F.y, F.z`` (in that order), else None."""
    cols = tuple(columns)
    if len(cols) != 3 or not all("." in c for c in cols):
        return None
    frame = cols[0].rsplit(".", 1)[0]
    return frame if cols == tuple(f"{frame}.{a}" for a in ("x", "y", "z")) else None


def read_sources(
    paths: Sequence[str | os.PathLike[str]],
    columns: Sequence[str] | None = None,
    *,
    frame: str | None = None,
    topic: str | None = None,
    robot: str | None = None,
    package_dirs: dict[str, str] | None = None,
) -> tuple[list[Demo], str]:
    """The demos of ``paths`` and the frame name they describe (see the module docstring).

    ``frame`` None: the frame the columns name when they are one frame's ``F.x, F.y, F.z``
    (a multi-frame CSV's ``--columns r_hand.x,r_hand.y,r_hand.z`` describe ``r_hand``), else
    ``ee``."""
    from kinteach.demo.readers import read_demos

    name, link = split_frame("ee" if frame is None else frame)
    if robot is None:
        demos = read_demos(paths, columns, topic=topic, link=link)
        if frame is None and demos:
            name = columns_frame(demos[0].columns) or name
        return demos, name
    from kinteach.demo.fk import frame_demo
    from kinteach.robot import load_robot

    r = load_robot(robot, frames={name: link} if link else None, package_dirs=package_dirs)
    demos = read_demos(paths, None, topic=topic, link=link)
    out = [d if d.columns == ("x", "y", "z") else frame_demo(d, r, name) for d in demos]
    if columns is not None:
        out = [d.select(tuple(columns)) for d in out]
    return out, name
