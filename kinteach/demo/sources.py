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


def read_sources(
    paths: Sequence[str | os.PathLike[str]],
    columns: Sequence[str] | None = None,
    *,
    frame: str = "ee",
    topic: str | None = None,
    robot: str | None = None,
    package_dirs: dict[str, str] | None = None,
) -> tuple[list[Demo], str]:
    """The demos of ``paths`` and the frame name they describe (see the module docstring)."""
    from kinteach.demo.readers import read_demos

    name, link = split_frame(frame)
    if robot is None:
        return read_demos(paths, columns, topic=topic, link=link), name
    from kinteach.demo.fk import frame_demo
    from kinteach.robot import load_robot

    r = load_robot(robot, frames={name: link} if link else None, package_dirs=package_dirs)
    demos = read_demos(paths, None, topic=topic, link=link)
    out = [d if d.columns == ("x", "y", "z") else frame_demo(d, r, name) for d in demos]
    if columns is not None:
        out = [d.select(tuple(columns)) for d in out]
    return out, name
