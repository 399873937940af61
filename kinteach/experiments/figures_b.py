"""Figures of the seed 001 experiments (Figs. 6-7 of [Lee2011]).

Built like ``kinteach.plot``: ``matplotlib.figure.Figure`` on the Agg canvas in the default
style, PNG bytes without metadata, so the same runs give the same pictures. matplotlib is
imported inside the functions (``kinteach.plot.figure``). Shared by b-dance and b-tube: one
function per figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.plot.figure import STRIP, panel_figure, save_png


def dance_heights_figure(
    trajs: Sequence[Any],
    hand_z_index: Sequence[int],
    training: Sequence[tuple[np.ndarray, np.ndarray]],
    out: Path,
    *,
    intended: float,
    windows: Sequence[tuple[float, float]] = (),
) -> None:
    """Fig. 6: the right-hand height against time at each learning step, one panel per step.

    Panel k (k = 0 .. len(trajs) - 1): the training data so far (``training[:k + 1]``, each
    ``(t (T,) s, z (T,) m)``: the observational demo, then the taught runs) dashed black; the
    generated hand height of primitive k (``trajs[k].mean[:, hand_z_index[k]]``) solid red;
    the intended height dotted; the correction window of the step that made primitive k shaded.
    """
    n = len(trajs)
    letters = "abcdefghij"
    with panel_figure(
        n,
        1,
        title="right-hand height per learning step ([Lee2011] Fig. 6)",
        panel=STRIP,
        sharex=True,
    ) as (fig, axs):
        for k in range(n):
            ax = axs[k, 0]
            for j, (t, z) in enumerate(training[: k + 1]):
                ax.plot(
                    t,
                    z,
                    "--",
                    color="k",
                    lw=0.9,
                    alpha=0.5 + 0.5 * (j == k),
                    label="training data" if j == 0 else None,
                )
            tr = trajs[k]
            ax.plot(
                tr.t, tr.mean[:, hand_z_index[k]], "-", color="tab:red", lw=1.6, label="generated"
            )
            ax.axhline(intended, color="tab:blue", ls=":", lw=1.2, label="intended (face)")
            if 1 <= k <= len(windows):
                a, b = windows[k - 1]
                ax.axvspan(a, b, color="0.85", zorder=0, label="correction window")
            ax.set_ylabel(f"({letters[k % len(letters)]}) z [m]")
            ax.grid(True, lw=0.4, alpha=0.5)
            if k == 0 or k == 1:
                ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        axs[-1, 0].set_xlabel("t [s]")
        save_png(fig, out, force=True)


def tube_errors_figure(
    with_tube: dict[str, tuple[np.ndarray, np.ndarray]],
    without_tube: dict[str, tuple[np.ndarray, np.ndarray]],
    radii: dict[str, Any],
    out: Path,
    *,
    units: dict[str, str],
    without_label: str = "without torso tube",
) -> None:
    """Fig. 7: per frame component (torso orientation, elbow position, hand position and
    orientation; the keys of ``with_tube``) the deviation from the reference against time,
    solid with every tube, dashed without the torso tube, the tube radius dotted.

    ``with_tube[label] = (t (T,) s, deviation (T,) m or rad)``; ``radii[label]`` in the same
    unit (the run with the tubes): a number or a curve ``(t (T,), radius (T,))``;
    ``units[label]`` the axis unit; ``without_label`` names the dashed run.
    """
    labels = list(with_tube)
    with panel_figure(
        len(labels),
        1,
        title="Cartesian errors against the tube radii ([Lee2011] Fig. 7)",
        panel=STRIP,
        sharex=True,
    ) as (fig, axs):
        for r, label in enumerate(labels):
            ax = axs[r, 0]
            t, e = with_tube[label]
            ax.plot(t, e, "-", color="tab:blue", lw=1.4, label="with tube")
            t2, e2 = without_tube[label]
            ax.plot(t2, e2, "--", color="tab:red", lw=1.2, label=without_label)
            rad = radii[label]
            if isinstance(rad, tuple):
                ax.plot(rad[0], rad[1], color="k", ls=":", lw=1.0, label="tube radius")
            else:
                ax.axhline(rad, color="k", ls=":", lw=1.0, label="tube radius")
            ax.set_ylabel(f"{label}\n[{units[label]}]", fontsize=8)
            ax.set_ylim(bottom=0.0)
            ax.grid(True, lw=0.4, alpha=0.5)
            if r == 0:
                ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        axs[-1, 0].set_xlabel("time [s]")
        save_png(fig, out, force=True)
