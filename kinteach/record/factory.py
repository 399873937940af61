"""``open_run_log``: the run-log writer for a target, synchronous or from a log process.

``RunLogWriter`` always writes in the calling process; ``BackgroundRunLogWriter`` (same API,
same bytes) hands the JSON formatting, zstd compression and file writes to a log process on
another core, so the loop only packs floats. ``open_run_log`` picks one by ``background_wanted``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from typing import BinaryIO

from kinteach.record.writer import RunLogWriter

#: ``KINTEACH_LOG_WRITER=sync`` makes ``open_run_log`` write run logs in the calling process.
LOG_WRITER_ENV = "KINTEACH_LOG_WRITER"


def background_wanted(target: object, background: bool | None = None) -> bool:
    """Whether ``open_run_log(target, background=...)`` writes from a log process: only for a
    path target (not ``"-"``), ``background`` not False, ``KINTEACH_LOG_WRITER`` not ``sync``,
    on a POSIX x86 machine (the shared ring's memory-ordering assumption, ``record.ring``)."""
    if background is False or not isinstance(target, str | os.PathLike) or str(target) == "-":
        return False
    if background is None and os.environ.get(LOG_WRITER_ENV, "").strip().lower() == "sync":
        return False
    from kinteach.record.ring import usable

    return usable() and bool(sys.executable)


def open_run_log(
    target: str | os.PathLike[str] | BinaryIO,
    *,
    force: bool = False,
    metadata: Mapping[str, str] | None = None,
    urdf_text: str | None = None,
    urdf_name: str = "robot.urdf",
    background: bool | None = None,
) -> RunLogWriter:
    """A run-log writer for ``target`` (arguments as ``RunLogWriter``'s).

    Args:
        background: write a path target from a log process (``BackgroundRunLogWriter``):
            None (default) = yes unless ``KINTEACH_LOG_WRITER=sync`` is set or the machine
            cannot (``background_wanted``); True = yes where the machine can; False = in this
            process. Streams (``"-"``, a pipe) are always written in this process.
    """
    kw = {"force": force, "metadata": dict(metadata or {}), "urdf_text": urdf_text,
          "urdf_name": urdf_name}  # fmt: skip
    if background_wanted(target, background):
        from kinteach.record.background import BackgroundRunLogWriter

        return BackgroundRunLogWriter(target, **kw)  # type: ignore[arg-type]
    return RunLogWriter(target, **kw)
