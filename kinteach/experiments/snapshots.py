"""Fig. 5's form in both seeds: the robot of several runs at the same times, one strip per run.

Rendered by ``kinteach.render`` (``render_snapshots``, which replays a run log), so it needs a
working MuJoCo renderer; the experiments catch its failure and say so in their notes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

STACKS = ("rows", "columns")


def snapshot_figure(
    logs: Sequence[Path],
    times: Sequence[float],
    out: Path,
    *,
    stack: str,
    camera: Mapping[str, Any] | None = None,
) -> None:
    """Write ``out`` (PNG): each run log rendered at ``times`` [s] (a strip, the times side by
    side), the strips stacked as ``"rows"`` (cut to the narrowest) or ``"columns"`` (cut to
    the shortest); ``camera``: ``kinteach.render.camera.Camera``'s keywords, one view for all
    (default: the renderer's)."""
    from kinteach.render import render_snapshots
    from kinteach.render.camera import Camera
    from kinteach.render.video import write_png

    if stack not in STACKS:
        raise ValueError(f"stack must be one of {STACKS}, not {stack!r}")
    cam = None if camera is None else Camera(**camera)
    strips = [render_snapshots(log, times, camera=cam) for log in logs]
    if stack == "rows":
        w = min(x.shape[1] for x in strips)
        image = np.vstack([x[:, :w] for x in strips])
    else:
        h = min(x.shape[0] for x in strips)
        image = np.hstack([x[:h] for x in strips])
    write_png(out, image, force=True)
