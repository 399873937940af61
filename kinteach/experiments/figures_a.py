"""Figures of the seed 000 experiments (Figs. 2-7 of [Saveriano2015]).

Built like ``kinteach.plot``: ``matplotlib.figure.Figure`` on the Agg canvas in the default
style, PNG bytes without metadata, so the same runs give the same pictures. matplotlib is
imported inside the functions. The optional scene snapshot renders MuJoCo offscreen
(``MUJOCO_GL=egl``) and returns None when rendering is not available.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.plot.figure import STRIP, panel_figure, save_png, shade_intervals

MM_PER_M = 1000.0
AXES = ("x", "y", "z")


def batch_figure(prim: Any, demos: Sequence[Any], out: Path) -> None:
    """Fig. 2: demos (dashed), the states' 2-sigma ellipses, the generated motion (red)."""
    from kinteach.plot.primitive import plot_primitive

    plot_primitive([prim], demos, out, force=True)


def lineage_figure(prims: Sequence[Any], demos: Sequence[Any], out: Path) -> None:
    """Fig. 4: a refinement lineage (oldest first) with the demonstrations that made it."""
    from kinteach.plot.primitive import plot_primitive

    plot_primitive(list(prims), list(demos), out, force=True)


def _colours(n: int) -> list:
    from matplotlib import colormaps

    return [colormaps["viridis"](v) for v in np.linspace(0.0, 0.85, max(n, 1))]


def iterations_figure(
    runs: Sequence[tuple[str, Any]],
    out: Path,
    *,
    frame: str,
    title: str,
    axes_idx: Sequence[int] = (0, 1),
    target: Sequence[float] | None = None,
    mark_t: float | None = None,
) -> None:
    """Fig. 3 (and 4): coordinates of ``frame`` against time, one line per run.

    ``runs``: (label, RunSeries) oldest first; ``target`` draws a goal line per axis;
    ``mark_t`` a vertical line where the teacher starts.
    """
    n = len(axes_idx)
    with panel_figure(n, 1, title=title, panel=STRIP, sharex=True) as (fig, axs):
        cols = _colours(len(runs))
        for r, k in enumerate(axes_idx):
            ax = axs[r, 0]
            for (label, s), c in zip(runs, cols, strict=True):
                ax.plot(s.t, s.pos[frame][:, k], "-", color=c, lw=1.4, label=label)
                shade_intervals(ax, s.t, s.mask)
            if target is not None:
                ax.axhline(target[k], color="k", ls=":", lw=1.0, label="target")
            if mark_t is not None:
                ax.axvline(mark_t, color="0.4", ls="--", lw=0.8)
            ax.set_ylabel(f"{frame} {AXES[k]} [m]")
            ax.grid(True, lw=0.4, alpha=0.5)
            if r == 0:
                ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        axs[-1, 0].set_xlabel("t [s] (grey: teacher interacting)")
        save_png(fig, out, force=True)


def weights_error_figure(
    runs: Sequence[tuple[str, Any]], out: Path, *, title: str, definitions: Sequence[str]
) -> None:
    """Fig. 7: per run (column) the TTC barycentric weights (top) and the EE error (bottom)."""
    m = len(runs)
    with panel_figure(2, m, title=title, sharex=True) as (fig, axs):
        for j, (label, s) in enumerate(runs):
            ax = axs[0, j]
            shade_intervals(ax, s.t, s.mask, label="interaction")
            for i in range(s.ttc_w.shape[1] if s.ttc_w.ndim == 2 else 0):
                name = definitions[i] if i < len(definitions) else f"w{i + 1}"
                ax.plot(s.ttc_t, s.ttc_w[:, i], lw=1.3, label=name)
            ax.set_ylim(-0.05, 1.05)
            ax.set_title(label, fontsize=10)
            ax.set_ylabel("barycentric w")
            ax.grid(True, lw=0.4, alpha=0.5)
            ax.legend(fontsize=7, loc="best")
            ax = axs[1, j]
            shade_intervals(ax, s.t, s.mask)
            ax.plot(s.t, s.error("ee") * MM_PER_M, "k-", lw=1.0)
            ax.set_ylabel("EE error [mm]")
            ax.set_xlabel("t [s]")
            ax.grid(True, lw=0.4, alpha=0.5)
        save_png(fig, out, force=True)


def errors_figure(
    runs: Sequence[tuple[str, Any]], out: Path, *, title: str, frame: str = "ee"
) -> None:
    """Fig. 6: the tracking error of ``frame`` against time, one panel per run."""
    n = len(runs)
    with panel_figure(n, 1, title=title, panel=STRIP, sharex=True) as (fig, axs):
        for r, (label, s) in enumerate(runs):
            ax = axs[r, 0]
            shade_intervals(ax, s.t, s.mask, label="interaction")
            ax.plot(s.t, s.error(frame) * MM_PER_M, "k-", lw=1.0, label=f"{label}: |e|")
            ax.set_ylabel("error [mm]")
            ax.set_title(label, fontsize=10)
            ax.grid(True, lw=0.4, alpha=0.5)
            ax.legend(fontsize=8, loc="upper left")
        axs[-1, 0].set_xlabel("t [s]")
        save_png(fig, out, force=True)


def clearance_figure(
    runs: Sequence[tuple[str, np.ndarray, np.ndarray]], out: Path, *, title: str
) -> None:
    """Elbow-obstacle distance against time, one line per run (label, t (T,), d (T,) m)."""
    with panel_figure(1, 1, title=title, panel=STRIP) as (fig, axs):
        ax = axs[0, 0]
        for (label, t, d), c in zip(runs, _colours(len(runs)), strict=True):
            ax.plot(t, d * MM_PER_M, color=c, lw=1.3, label=label)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("elbow surface to obstacle [mm]")
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        save_png(fig, out, force=True)


def render_snapshots(
    robot_name: str, scene: Any, configs: Sequence[tuple[str, np.ndarray]], out: Path
) -> bool:
    """Fig. 5: the robot at configurations ``configs`` (label, q (nq,)) beside each other.

    Renders MuJoCo offscreen through EGL (docs/design.md 6: works on these CPU machines). MuJoCo
    picks its GL backend when it is first imported (the simulation did that long before, with
    ``MUJOCO_GL`` unset: GLFW, which has no display here), so an EGL context is created and made
    current explicitly before the renderer (whose own GLFW attempt then only warns; silenced).
    ``MUJOCO_GL`` set to another backend is respected. Returns False, writing nothing, when
    offscreen rendering is not available on this machine.
    """
    import warnings

    os.environ.setdefault("MUJOCO_GL", "egl")
    ctx = None
    try:
        import mujoco

        from kinteach.robot import load_robot

        robot = load_robot(robot_name)
        mj = robot.mujoco(obstacles=tuple(scene.obstacles))
        m = mj.model
        d = mujoco.MjData(m)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if os.environ["MUJOCO_GL"] == "egl":
                from mujoco.egl import GLContext

                ctx = GLContext(480, 360)
                ctx.make_current()
            renderer = mujoco.Renderer(m, height=360, width=480)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (-0.3, 0.0, 0.45)
        cam.distance, cam.azimuth, cam.elevation = 1.5, 150.0, -20.0
        images = []
        for _, q in configs:
            mj.set_state(d, np.asarray(q, dtype=float), np.zeros(m.nv))
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera=cam)
            images.append(renderer.render().copy())
        renderer.close()
    except Exception:
        return False
    finally:
        if ctx is not None:
            ctx.free()
    with panel_figure(1, len(images), title="elbow refinement: snapshots") as (fig, axs):
        for ax, img, (label, _) in zip(axs[0], images, configs, strict=True):
            ax.imshow(img)
            ax.set_title(label, fontsize=10)
            ax.set_axis_off()
        save_png(fig, out, force=True)
    return True
