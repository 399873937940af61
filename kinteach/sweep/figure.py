"""The sweep's summary figure: one metric over the swept parameters.

Two numeric grid parameters make a heat map (metric per cell, the cell's mean over random
draws), one makes a line (with every draw as a dot); otherwise the metric is plotted over the
task index. Failed tasks (no value) are left blank and counted in the title.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from kinteach.sweep.results import flat_row


def _number(v: Any) -> float | None:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def write_figure(
    path: Path,
    rows: Iterable[Mapping[str, Any]],
    grid: Sequence[tuple[str, Sequence[Any]]],
    metric: str,
    title: str,
) -> Path:
    """Draw ``metric`` of ``rows`` over the grid into ``path`` (PNG, written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from kinteach.fileio import atomic_output

    numeric = [(k, v) for k, v in grid if all(_number(x) is not None for x in v)]
    keys = [k for k, _ in numeric[:2]]
    points: list[tuple[tuple[Any, ...], float | None]] = []
    for row in rows:
        cells = flat_row(row)
        points.append((tuple(cells.get(k) for k in keys), _number(cells.get(metric))))
    missing = sum(1 for _, m in points if m is None)
    fig, ax = plt.subplots(figsize=(6.0, 4.5), dpi=100)
    if len(keys) == 2:
        xs, ys = list(numeric[0][1]), list(numeric[1][1])
        total = np.zeros((len(ys), len(xs)))
        count = np.zeros((len(ys), len(xs)))
        for (x, y), m in points:
            if m is not None:
                total[ys.index(y), xs.index(x)] += m
                count[ys.index(y), xs.index(x)] += 1
        Z = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        for i in range(len(ys)):
            for j in range(len(xs)):
                if np.isfinite(Z[i, j]):
                    ax.text(j, i, f"{Z[i, j]:.3g}", ha="center", va="center", color="w")
        ax.set_xlabel(keys[0])
        ax.set_ylabel(keys[1])
        fig.colorbar(im, ax=ax, label=metric)
    elif len(keys) == 1:
        pts = [(p[0], m) for p, m in points if m is not None]
        ax.plot([p for p, _ in pts], [m for _, m in pts], "o", alpha=0.6)
        xs = list(numeric[0][1])
        means = [np.mean([m for p, m in pts if p == x] or [np.nan]) for x in xs]
        ax.plot(xs, means, "-", color="k")
        ax.set_xlabel(keys[0])
        ax.set_ylabel(metric)
    else:
        ax.plot(range(len(points)), [np.nan if m is None else m for _, m in points], "o")
        ax.set_xlabel("task index")
        ax.set_ylabel(metric)
    note = f" ({missing} without a value)" if missing else ""
    ax.set_title(f"{title}{note}", fontsize=10)
    fig.tight_layout()
    with atomic_output(path, force=True) as f:
        fig.savefig(f, format="png", metadata={"Software": None})
    plt.close(fig)
    return path
