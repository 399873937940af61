"""Runs you can watch: a run log replayed with MuJoCo's offscreen renderer.

``render_video(log, out)`` writes an ``.mp4``/``.gif`` (one frame per 1/fps of sim time),
``render_snapshots(log, times)`` returns a strip of frames like the papers' figures (for the
experiments' snapshot figures), ``write_snapshots`` writes it as PNG. Each frame shows the
robot as logged, the primitive frame's reference path (blue) and path so far (grey), the tube
(green, when the run has one), the teacher's force as a red arrow at its point, and the
estimated contact point (yellow) with the estimated force (orange). Modules: ``replay`` (the
log's series), ``camera``, ``draw`` (overlays), ``frames`` (the renderer), ``video``.

Notation
--------
====== ========================================================= ======
symbol meaning                                                   unit
====== ========================================================= ======
fps    frames per second of sim time                             1/s
t_k    sim time of frame k, t_k = k / fps                        s
q      logged joint positions                                    rad
F      teacher force (ground truth, /wrench applied)             N
f_e    estimated external force at the contact point             N
delta  tube radius (translation)                                 m
====== ========================================================= ======
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinteach.render.camera import Camera, parse_size

__all__ = ["Camera", "RenderReport", "parse_size", "render_snapshots", "render_video",
           "write_snapshots"]  # fmt: skip

DEFAULT_SIZE = (640, 480)
DEFAULT_FPS = 25.0
DEFAULT_SNAPSHOTS = 5  # snapshots of a .png without --snapshots: evenly spread over the run


@dataclass(frozen=True, slots=True)
class RenderReport:
    """What a render wrote: the file, its frames and their sim times [s]."""

    output: str
    frames: int
    times: tuple[float, ...]


def render_video(
    log: str | Path,
    output: str | Path,
    *,
    fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: Camera | None = None,
    force: bool = False,
) -> RenderReport:
    """Write the run in ``log`` as a video (``.mp4`` or ``.gif``), one frame per 1/fps s."""
    from kinteach.render.frames import frame_times, iter_frames
    from kinteach.render.replay import load_replay
    from kinteach.render.video import write_video

    replay = load_replay(log)
    times = frame_times(replay.duration, fps)
    n = write_video(output, iter_frames(replay, times, size, camera or Camera()), fps, force=force)
    return RenderReport(str(output), n, tuple(float(t) for t in times))


def render_snapshots(
    log: str | Path,
    times: Sequence[float] | None = None,
    *,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: Camera | None = None,
) -> np.ndarray:
    """(H + label, n W, 3) uint8: the run at ``times`` [s] side by side (default: 5 times
    spread over the run), each labelled with its time."""
    from kinteach.errors import InputError
    from kinteach.render.frames import iter_frames
    from kinteach.render.replay import load_replay
    from kinteach.render.video import snapshot_strip

    replay = load_replay(log)
    if times is None:
        times = list(np.linspace(0.0, replay.duration, DEFAULT_SNAPSHOTS))
    bad = [t for t in times if not 0.0 <= t <= replay.duration + 1e-9]
    if not times or bad:
        raise InputError(
            f"--snapshots must be times in [0, {replay.duration:g}] s (the run), got {list(times)}",
            path=log,
        )
    frames = list(iter_frames(replay, times, size, camera or Camera()))
    return snapshot_strip(frames, list(times))


def write_snapshots(
    log: str | Path,
    output: str | Path,
    times: Sequence[float] | None = None,
    *,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: Camera | None = None,
    force: bool = False,
) -> RenderReport:
    """Write ``render_snapshots`` as a PNG."""
    from kinteach.render.video import write_png

    strip = render_snapshots(log, times, size=size, camera=camera)
    if times is None:
        from kinteach.render.replay import load_replay

        times = list(np.linspace(0.0, load_replay(log).duration, DEFAULT_SNAPSHOTS))
    write_png(output, strip, force=force)
    return RenderReport(str(output), len(times), tuple(float(t) for t in times))
