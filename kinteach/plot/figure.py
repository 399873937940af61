"""Deterministic matplotlib figures: fixed style, size and dpi; PNG bytes without metadata.

Figures are built on ``matplotlib.figure.Figure`` with the Agg canvas (no pyplot, no global
state, no display), inside ``matplotlib.style.context("default")`` so a user's matplotlibrc
cannot change the picture. ``png_bytes`` drops the "Software" tag (the only varying text
chunk), so the same inputs give the same bytes with the same matplotlib.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections.abc import Iterator
from typing import Any

import numpy as np

from kinteach.fileio import atomic_write

DPI = 100  # pixels per inch of every saved picture
PANEL_WIDTH_IN = 5.6  # width of one panel column, in inches
PANEL_HEIGHT_IN = 3.4  # height of one panel row, in inches
HEADER_IN = 0.5  # room above the panels for the title, in inches


PanelSize = tuple[float, float]
PANEL = (PANEL_WIDTH_IN, PANEL_HEIGHT_IN)
STRIP = (2 * PANEL_WIDTH_IN, 2.5)  # a wide, low panel for stacked time series, inches


def figure_size_px(rows: int, cols: int, panel: PanelSize = PANEL) -> tuple[int, int]:
    """(width, height) in pixels of a ``rows x cols`` figure of ``panel``-sized panels."""
    w_in, h_in = _size_in(rows, cols, panel)
    return int(round(w_in * DPI)), int(round(h_in * DPI))


def _size_in(rows: int, cols: int, panel: PanelSize) -> tuple[float, float]:
    return cols * panel[0], rows * panel[1] + HEADER_IN


@contextlib.contextmanager
def panel_figure(
    rows: int, cols: int, *, title: str, panel: PanelSize = PANEL, sharex: bool = False
) -> Iterator[tuple[Any, np.ndarray]]:
    """A figure with a ``rows x cols`` grid of axes (returned as a 2-D object array)."""
    import matplotlib.style
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    with matplotlib.style.context("default"):
        fig = Figure(figsize=_size_in(rows, cols, panel), dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        axes = np.asarray(fig.subplots(rows, cols, squeeze=False, sharex=sharex), dtype=object)
        fig.suptitle(title, fontsize=12)
        yield fig, axes


def png_bytes(fig: Any) -> bytes:
    """The figure as PNG bytes at ``DPI``, with no Software/date metadata."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def save_png(fig: Any, out: str | os.PathLike[str], *, force: bool) -> None:
    """Render ``fig`` and write it atomically to ``out`` (``-`` for stdout)."""
    atomic_write(out, png_bytes(fig), force=force)


def ellipse(ax: Any, center: np.ndarray, cov: np.ndarray, *, n_sigma: float = 2.0, **kw) -> None:
    """Draw the ``n_sigma`` contour of a 2-D Gaussian ``N(center (2,), cov (2, 2))`` on ``ax``."""
    from matplotlib.patches import Ellipse

    lam, V = np.linalg.eigh(0.5 * (cov + cov.T))  # (2,), (2, 2) ascending eigenvalues
    lam = np.clip(lam, 0.0, None)
    angle = float(np.degrees(np.arctan2(V[1, 1], V[0, 1])))  # major axis direction
    width, height = 2.0 * n_sigma * np.sqrt(lam[1]), 2.0 * n_sigma * np.sqrt(lam[0])
    ax.add_patch(Ellipse(tuple(center), width, height, angle=angle, **kw))


def shade_intervals(ax: Any, t: np.ndarray, mask: np.ndarray, *, label: str | None = None) -> None:
    """Shade the time intervals where ``mask`` (T,) is True (interaction), grey."""
    mask = np.asarray(mask, dtype=bool)
    if t.size == 0 or not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    for k, (i0, i1) in enumerate(zip(edges[::2], edges[1::2], strict=True)):
        ax.axvspan(
            t[i0], t[min(i1, t.size) - 1], color="0.85", zorder=0, label=label if k == 0 else None
        )
