"""Pictures of run logs: what a closed-loop run did, as in [Saveriano2015] Fig. 6.

Stacked panels against time, the teacher's interaction intervals shaded grey in each:

1. tracking of the run's primitive frame: actual (solid) and reference (dashed) x, y, z [m];
2. tracking error pos - ref_pos of the primitive frame per axis and its norm, and the norm of
   every other frame that has a reference [mm];
3. applied force norm (ground truth, sum of the teacher's forces) and the estimated external
   force norm |f_e| [N] (``/wrench``), when logged;
4. TTC's barycentric weights w_j (``/ttc``), when logged;
5. tube deviation against tube radius per frame [mm] (``/tube``), when logged.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from kinteach.record.reader import RunLog

from kinteach.errors import InputError
from kinteach.plot.figure import STRIP, panel_figure, save_png, shade_intervals

AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")  # x, y, z
MM_PER_M = 1000.0


def _open(runlog: RunLog | str | os.PathLike[str]) -> RunLog:
    from kinteach.record import RunLog

    return runlog if isinstance(runlog, RunLog) else RunLog.open(runlog)


def _primary_frame(log: RunLog, names: list[str]) -> str:
    meta = log.metadata.get("frame")
    if meta in names:
        return meta
    return "ee" if "ee" in names else names[0]


def _title(log: RunLog, frame: str) -> str:
    name = Path(log.path).name
    robot = log.metadata.get("robot", "?")
    ctrl = log.metadata.get("controller")
    parts = [f"run {name}", f"robot {robot}"]
    if ctrl:
        parts.append(f"controller {ctrl}")
    parts += [f"frame {frame}", f"status {log.status}", f"{log.end_time:.2f} s"]
    return ", ".join(parts)


def plot_run(
    runlog: RunLog | str | os.PathLike[str], out: str | os.PathLike[str], *, force: bool = False
) -> None:
    """Draw the run log ``runlog`` (a path or an open ``kinteach.record.RunLog``) to ``out``.

    Raises InputError if it is not a readable run log or logged no ``/frames``.
    """
    log = _open(runlog)
    names = log.frame_names()
    if not names:
        raise InputError("logged no frames (/frames); nothing to plot", path=log.path)
    frame = _primary_frame(log, names)
    topics = set(log.topics())
    tm, mask = log.interaction_mask()
    panels = ["tracking", "error"]
    panels += [
        p
        for p, topic in (("force", "/wrench"), ("ttc", "/ttc"), ("tube", "/tube"))
        if topic in topics
    ]
    with panel_figure(len(panels), 1, title=_title(log, frame), panel=STRIP, sharex=True) as (
        fig,
        axes,
    ):
        for i, (ax, kind) in enumerate(zip(axes[:, 0], panels, strict=True)):
            shade_intervals(ax, tm, mask, label="interaction" if i == 0 else None)
            _PANELS[kind](ax, log, frame, names)
            ax.grid(True, lw=0.4, alpha=0.5)
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        axes[-1, 0].set_xlabel("t [s]")
        save_png(fig, out, force=force)


def _tracking(ax: Axes, log: RunLog, frame: str, names: list[str]) -> None:
    t, pos, ref = log.frame_trajectory(frame)  # (T,), (T, 3), (T, 3)
    for k, (axis, c) in enumerate(zip("xyz", AXIS_COLOURS, strict=True)):
        ax.plot(t, pos[:, k], "-", color=c, lw=1.3, label=f"{axis}")
        if np.isfinite(ref[:, k]).any():
            ax.plot(t, ref[:, k], "--", color=c, lw=1.0, label=f"{axis} ref")
    ax.set_ylabel(f"{frame} position [m]")
    ax.set_title(f"{frame}: actual (solid) and reference (dashed)", fontsize=10)


def _error(ax: Axes, log: RunLog, frame: str, names: list[str]) -> None:
    drawn = False
    for name in [frame, *(n for n in names if n != frame)]:
        t, pos, ref = log.frame_trajectory(name)
        e = (pos - ref) * MM_PER_M  # (T, 3), NaN without a reference
        if not np.isfinite(e).any():
            continue
        if name == frame:
            for k, (axis, c) in enumerate(zip("xyz", AXIS_COLOURS, strict=True)):
                ax.plot(t, e[:, k], "-", color=c, lw=0.8, alpha=0.8, label=f"{name} {axis} error")
        ax.plot(
            t,
            np.linalg.norm(e, axis=1),
            lw=1.5,
            color="k" if name == frame else None,
            label=f"{name} |error|",
        )
        drawn = True
    if not drawn:
        ax.text(0.5, 0.5, "no reference logged", transform=ax.transAxes, ha="center")
    ax.set_ylabel("tracking error [mm]")
    ax.set_title("tracking error pos - ref: per axis and norm", fontsize=10)


def _force(ax: Axes, log: RunLog, frame: str, names: list[str]) -> None:
    s = log.series("/wrench")
    if "applied_norm" in s:
        ax.plot(s["t"], s["applied_norm"], "k-", lw=1.3, label="applied (ground truth)")
    if "f_est_norm" in s:
        ax.plot(s["t"], s["f_est_norm"], "-", color="tab:orange", lw=1.1, label="estimated |f_e|")
    ax.set_ylabel("force norm [N]")
    ax.set_title("external force: applied vs estimated", fontsize=10)


def _ttc(ax: Axes, log: RunLog, frame: str, names: list[str]) -> None:
    s = log.series("/ttc")
    W = np.atleast_2d(np.asarray(s["weights"], dtype=float))  # (T, l)
    if W.shape[0] != s["t"].shape[0]:
        W = W.T
    for j in range(W.shape[1]):
        ax.plot(s["t"], W[:, j], lw=1.3, label=f"w{j + 1} (T{j + 1})")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("TTC weight")
    ax.set_title("Task Transition Control: barycentric weights", fontsize=10)


def _tube(ax: Axes, log: RunLog, frame: str, names: list[str]) -> None:
    _, msgs = log.messages("/tube")
    for i, name in enumerate(sorted({m["frame"] for m in msgs})):
        s = log.series("/tube", frame=name)
        c = f"C{i}"
        ax.plot(
            s["t"], s["deviation_t"] * MM_PER_M, "-", color=c, lw=1.2, label=f"{name} deviation"
        )
        ax.plot(s["t"], s["radius_t"] * MM_PER_M, "--", color=c, lw=1.0, label=f"{name} radius")
    ax.set_ylabel("translation [mm]")
    ax.set_title("refinement tube: deviation (solid) vs radius (dashed)", fontsize=10)


_PANELS = {"tracking": _tracking, "error": _error, "force": _force, "ttc": _ttc, "tube": _tube}
