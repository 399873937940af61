"""Primitives with their demonstrations, as in [Saveriano2015] Fig. 2 and [Lee2011] Fig. 6.

One panel per spatial dim against time: the demonstrations (black dashed; on the primitive's
time axis when it was learned on aligned time), each state's Gaussian
as the 2-sigma ellipse of its ``[t, dim]`` block of ``Sigma_i`` (blue), the generated mean
(red solid) and its tube ``mean +- delta`` (shaded). Then a 2-D panel of the first two dims
(x-y for a position primitive): demos, the 2-sigma ellipses of the spatial ``[dim0, dim1]``
blocks and the generated path. Several primitives (a refinement lineage, oldest first) are
overlaid by revision: every revision's mean on a red ramp, light (oldest) to dark (newest), with
a legend "rev 1", "rev 2", ...; the ellipses and the tube are those of the newest revision.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError
from kinteach.plot.figure import ellipse, panel_figure, save_png

N_SIGMA = 2.0  # ellipses drawn at 2 standard deviations
METHODS = ("continuous", "duration")


def _label(dim: str, unit: str) -> str:
    return f"{dim} [{unit}]" if unit else dim


def _demo_columns(demo: Demo, dims: Sequence[str]) -> np.ndarray:
    """The demo's samples (T, D) of ``dims``, InputError naming the demo if one is missing."""
    missing = [d for d in dims if d not in demo.columns]
    if missing:
        raise InputError(
            f"has no column {missing[0]!r} for the primitive's dims {', '.join(dims)}; "
            f"its columns: {', '.join(demo.columns)}",
            path=demo.source,
        )
    return demo.select(tuple(dims)).data


def _trajectory(prim, method: str):
    from kinteach.hmm import generate

    return generate(prim.model, method=method)


ELLIPSE_COLOUR = "tab:blue"
MEAN_COLOUR = "tab:red"


def _on_axis(prims, trajs, t: np.ndarray, X: np.ndarray):
    """A demo on the first primitive's time axis: warped by DTW onto its generated mean when
    the primitive was learned on aligned (or scaled) time, so demos and states line up; as
    recorded for a raw-time primitive or without one."""
    if not prims:
        return t, X
    mode = prims[0].time_axis
    if mode not in ("aligned", "scaled") or len(t) < 2:
        return t, X
    from kinteach.hmm.align import align_to

    grid, Xa, _ = align_to(trajs[0].mean, prims[0].model.dt, t, X, mode)
    return grid, Xa


def _mean_colours(n: int) -> list:
    """Colours of ``n`` overlaid revisions' means, light (oldest) to dark (newest)."""
    if n == 1:
        return [MEAN_COLOUR]
    from matplotlib import colormaps

    return [colormaps["Reds"](v) for v in np.linspace(0.4, 1.0, n)]


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


def _title(prims: Sequence, demos: Sequence[Demo], method: str) -> str:
    if not prims:
        return _plural(len(demos), "demonstration")
    p = prims[-1]
    revs = f"rev {p.revision}" if len(prims) == 1 else f"rev {prims[0].revision}-{p.revision}"
    return (
        f"{p.name} ({revs}): {p.model.n_states} states, {method} generation, "
        f"{_plural(len(demos), 'demonstration')}, ellipses {N_SIGMA:g} sigma"
    )


def _dims_of(prims: Sequence, demos: Sequence[Demo]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(dims, units) to draw: the primitives' (which must agree), else the first demo's columns."""
    if not prims:  # plain demo files carry no units: position-like names are in metres
        cols = demos[0].columns
        return cols, tuple("m" if c.rsplit(".", 1)[-1] in ("x", "y", "z") else "" for c in cols)
    dims = prims[0].dims
    for p in prims[1:]:
        if p.dims != dims:
            raise InputError(
                f"primitive {p.name!r} has dims {', '.join(p.dims)}, the first has "
                f"{', '.join(dims)}; overlay only one lineage"
            )
    return dims, prims[0].units


def plot_primitive(
    prims: Sequence,
    demos: Sequence[Demo],
    out: str | os.PathLike[str],
    *,
    method: str = "continuous",
    force: bool = False,
) -> None:
    """Draw primitives (a lineage, oldest first) and demonstrations to the PNG ``out``.

    ``prims`` are ``kinteach.primitive.Primitive``s sharing dims; with none, only the demos are
    drawn (by their own columns). ``method`` is the generation method of the drawn means.
    Raises InputError for primitives with different dims, a demo without a primitive dim, an
    unknown ``method`` or nothing to draw.
    """
    if method not in METHODS:
        raise InputError(f"unknown generation method {method!r}; allowed: {', '.join(METHODS)}")
    if not prims and not demos:
        raise InputError("nothing to plot: give primitives (.json) and/or demonstrations")
    dims, units = _dims_of(prims, demos)
    D = len(dims)
    trajs = [_trajectory(p, method) for p in prims]
    demo_data = [_on_axis(prims, trajs, d.t - d.t[0], _demo_columns(d, dims)) for d in demos]
    n_panels = D + (1 if D >= 2 else 0)
    cols = 1 if n_panels == 1 else 2
    rows = math.ceil(n_panels / cols)
    colours = _mean_colours(len(prims))
    labels = ["generated"] if len(prims) == 1 else [f"rev {p.revision}" for p in prims]
    with panel_figure(rows, cols, title=_title(prims, demos, method)) as (fig, axes):
        flat = list(axes.ravel())
        for ax in flat[n_panels:]:
            ax.set_axis_off()
        for k in range(D):
            ax = flat[k]
            for j, (t, X) in enumerate(demo_data):
                ax.plot(t, X[:, k], "k--", lw=0.9, label="demonstrations" if j == 0 else None)
            if prims:
                mu, Sigma = prims[-1].model.state_gaussians()  # (N, 1+D), (N, 1+D, 1+D)
                idx = [0, 1 + k]
                for n in range(mu.shape[0]):
                    ellipse(
                        ax,
                        mu[n, idx],
                        Sigma[n][np.ix_(idx, idx)],
                        n_sigma=N_SIGMA,
                        **_ELLIPSE_STYLE,
                        label="states" if n == 0 else None,
                    )
                tr = trajs[-1]
                m, r = tr.mean[:, k], tr.tube[:, k]  # (T,)
                ax.fill_between(
                    tr.t, m - r, m + r, color=colours[-1], alpha=0.15, lw=0, label="tube"
                )
            for tr, c, lab in zip(trajs, colours, labels, strict=True):
                ax.plot(tr.t, tr.mean[:, k], "-", color=c, lw=1.8, label=lab)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(_label(dims[k], units[k]))
            ax.set_title(f"{dims[k]} against time", fontsize=10)
            ax.grid(True, lw=0.4, alpha=0.5)
        if D >= 2:
            _projection(flat[D], prims, trajs, demo_data, dims, units, colours, labels)
        flat[0].legend(fontsize=8, loc="best")
        save_png(fig, out, force=force)


_ELLIPSE_STYLE = {"facecolor": (0.12, 0.47, 0.71, 0.2), "edgecolor": ELLIPSE_COLOUR, "lw": 1.0}


def _projection(ax, prims, trajs, demo_data, dims, units, colours, labels) -> None:
    """The first two dims against each other: demos, spatial ellipses, generated paths."""
    for j, (_, X) in enumerate(demo_data):
        ax.plot(X[:, 0], X[:, 1], "k--", lw=0.9, label="demonstrations" if j == 0 else None)
        ax.plot(*X[0, :2], "ko", ms=3)
    if prims:
        mu, Sigma = prims[-1].model.state_gaussians()
        for n in range(mu.shape[0]):
            ellipse(ax, mu[n, 1:3], Sigma[n, 1:3, 1:3], n_sigma=N_SIGMA, **_ELLIPSE_STYLE)
    for tr, c, lab in zip(trajs, colours, labels, strict=True):
        ax.plot(tr.mean[:, 0], tr.mean[:, 1], "-", color=c, lw=1.8, label=lab)
        ax.plot(*tr.mean[0, :2], "o", color=c, ms=4)
    ax.set_xlabel(_label(dims[0], units[0]))
    ax.set_ylabel(_label(dims[1], units[1]))
    ax.set_title(f"{dims[0]}-{dims[1]} projection (dots: starts)", fontsize=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.4, alpha=0.5)
