"""Tests of kinteach.plot.primitive and kinteach.plot.figure."""

from __future__ import annotations

import dataclasses
import struct

import numpy as np
import pytest

from kinteach.demo.types import Demo
from kinteach.errors import InputError
from kinteach.hmm.model import HMM
from kinteach.plot import plot_primitive
from kinteach.plot.figure import ellipse, figure_size_px, panel_figure, shade_intervals

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ANGLE_TOL_DEG = 1e-9  # eigen-decomposition of a 2x2 matrix is exact to round-off
LENGTH_TOL = 1e-12


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk."""
    assert data[:8] == PNG_SIGNATURE and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_primitive_png_size_and_determinism(tmp_path, pick_primitive, pick_demos):
    """A 3-D primitive with demos gives a valid PNG of 2 x 2 panels' size, and drawing it again
    gives the same bytes."""
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    plot_primitive([pick_primitive], pick_demos, a)
    plot_primitive([pick_primitive], pick_demos, b)
    data = a.read_bytes()
    assert png_size(data) == figure_size_px(2, 2)
    assert data == b.read_bytes()
    assert b"Software" not in data and b"matplotlib" not in data


def test_lineage_and_demos_only(tmp_path, pick_primitive, pick_demos):
    """A lineage overlay and a demos-only picture are valid PNGs and differ from the single
    primitive's picture."""
    rev2 = dataclasses.replace(pick_primitive, revision=2)
    single, lineage, only = tmp_path / "s.png", tmp_path / "l.png", tmp_path / "d.png"
    plot_primitive([pick_primitive], pick_demos, single)
    plot_primitive([pick_primitive, rev2], pick_demos[:2], lineage)
    plot_primitive([], pick_demos, only)
    for p in (lineage, only):
        assert png_size(p.read_bytes()) == figure_size_px(2, 2)
        assert p.read_bytes() != single.read_bytes()


def test_one_dim_primitive_has_one_panel(tmp_path, pick_primitive, pick_demos):
    """A 1-D primitive (seed 001 Fig. 6's hand height) is drawn as a single time panel."""
    m = pick_primitive.model
    keep = [0, 3]  # t, z
    model = HMM(
        m.initial,
        m.transition,
        m.weights,
        m.means[..., keep],
        m.covariances[..., keep, :][..., keep],
        m.dt,
    )
    prim = dataclasses.replace(pick_primitive, model=model, dims=("z",), units=("m",))
    demos = [d.select(("z",)) for d in pick_demos]
    out = tmp_path / "z.png"
    plot_primitive([prim], demos, out)
    assert png_size(out.read_bytes()) == figure_size_px(1, 1)


@pytest.mark.parametrize("case", ["method", "nothing", "dims", "column"])
def test_bad_input_writes_nothing(tmp_path, pick_primitive, pick_demos, case):
    """An unknown method, nothing to draw, a lineage with other dims and a demo missing a dim
    raise InputError and leave no output file."""
    out = tmp_path / "x.png"
    other = dataclasses.replace(pick_primitive, dims=("a", "b", "c"))
    wrong_demo = Demo(pick_demos[0].t, pick_demos[0].data, ("x", "y", "q"), source="w.csv")
    args = {
        "method": (([pick_primitive], pick_demos), {"method": "spline"}),
        "nothing": (([], []), {}),
        "dims": (([pick_primitive, other], []), {}),
        "column": (([pick_primitive], [wrong_demo]), {}),
    }[case]
    with pytest.raises(InputError) as err:
        plot_primitive(*args[0], out, **args[1])
    assert "\n" not in str(err.value)
    assert not out.exists()
    if case == "column":
        assert "w.csv" in str(err.value) and "'z'" in str(err.value)


def test_refuses_overwrite(tmp_path, pick_primitive):
    """An existing output is kept without force."""
    out = tmp_path / "x.png"
    out.write_bytes(b"old")
    with pytest.raises(InputError, match="exists"):
        plot_primitive([pick_primitive], [], out)
    assert out.read_bytes() == b"old"
    plot_primitive([pick_primitive], [], out, force=True)
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_ellipse_is_the_two_sigma_contour():
    """For Sigma = R diag(4, 1) R^T with R a 30 deg rotation, the 2-sigma ellipse has full axes
    2 * 2 * sqrt(4) = 8 and 2 * 2 * 1 = 4, is rotated by 30 deg and centred on the mean."""
    th = np.radians(30.0)
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    Sigma = R @ np.diag([4.0, 1.0]) @ R.T
    with panel_figure(1, 1, title="t") as (_, axes):
        ax = axes[0, 0]
        ellipse(ax, np.array([1.0, -2.0]), Sigma, n_sigma=2.0)
        (patch,) = ax.patches
    assert abs(patch.width - 8.0) < LENGTH_TOL and abs(patch.height - 4.0) < LENGTH_TOL
    assert abs((patch.angle - 30.0 + 90.0) % 180.0 - 90.0) < ANGLE_TOL_DEG
    assert patch.center == (1.0, -2.0)


def test_shade_intervals_one_span_per_run():
    """A mask with two True runs shades exactly two spans covering those times."""
    t = np.arange(10.0)
    mask = np.array([0, 1, 1, 0, 0, 0, 1, 1, 1, 0], dtype=bool)
    with panel_figure(1, 1, title="t") as (_, axes):
        ax = axes[0, 0]
        shade_intervals(ax, t, mask)
        spans = [p.get_x() for p in ax.patches]
        widths = [p.get_width() for p in ax.patches]
    assert spans == [1.0, 6.0] and widths == [1.0, 2.0]
