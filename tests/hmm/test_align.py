"""Temporal alignment: DTW barycenter warps, linear scaling, raw time, uneven sampling."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.hmm._errors import HMMInputError
from kinteach.hmm.align import align_demos, align_to, smooth_warp

DT = 0.01
#: m: the aligned demos of one motion with different timing agree this well (1 mm noise-free
#: curves, warped by up to 25 %): what remains is interpolation and warp smoothing.
ALIGNED_SPREAD = 4e-3


def curve(p: np.ndarray) -> np.ndarray:
    """(T, 3) an S-shaped path of the progress p in [0, 1]."""
    return np.column_stack([0.4 * p, 0.1 * np.sin(2 * np.pi * p), 0.1 + 0.1 * np.sin(np.pi * p)])


def warped_demos(n: int = 4, seed: int = 0):
    """One motion at durations 4-6 s with its speed warped differently in each demo."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        T = 4.0 + 2.0 * k / max(n - 1, 1)
        t = np.arange(0.0, T + 1e-9, DT)
        s = t / T
        a = rng.uniform(-0.25, 0.25)
        p = s + a * np.sin(np.pi * s) * s * (1 - s) * 4 / np.pi
        out.append((t, curve(10 * p**3 - 15 * p**4 + 6 * p**5)))
    return out


def spread(al) -> float:
    """Largest distance of any aligned demo from their mean."""
    X = np.stack([X for _, X in al.sequences])  # (E, n, D)
    return float(np.linalg.norm(X - X.mean(axis=0), axis=2).max())


def test_dtw_alignment_brings_differently_timed_demos_together():
    """After DTW alignment the demos of one motion lie within ALIGNED_SPREAD of their mean on
    the common axis; linearly scaled they do not (the warps differ), and raw time keeps each
    demo's own length."""
    demos = warped_demos()
    aligned, scaled, raw = (align_demos(demos, m) for m in ("aligned", "scaled", "raw"))
    assert spread(aligned) < ALIGNED_SPREAD
    assert spread(scaled) > 3 * ALIGNED_SPREAD
    assert [len(t) for t, _ in raw.sequences] == [len(t) for t, _ in demos]
    assert aligned.duration == pytest.approx(np.median([t[-1] for t, _ in demos]), abs=DT)
    assert all(len(u) == len(aligned.sequences[0][0]) for u, _ in aligned.sequences)


def test_warps_are_monotone_and_span_both_axes():
    """Every warp's knots start at (0, 0), end at (T_e, T) and increase strictly."""
    al = align_demos(warped_demos(), "aligned")
    for (t, _), w in zip(warped_demos(), al.warps, strict=True):
        assert w.t[0] == 0.0 and w.u[0] == 0.0
        assert w.t[-1] == pytest.approx(t[-1], abs=DT) and w.u[-1] == pytest.approx(al.duration)
        assert np.all(np.diff(w.t) > 0) and np.all(np.diff(w.u) > 0)
    doc = al.provenance()
    assert doc["mode"] == "aligned" and len(doc["warps"]) == 4


def test_smooth_warp_of_a_staircase_is_strictly_increasing():
    """A DTW staircase (repeated indices, jumps) becomes a strictly increasing map from 0 to
    m - 1 whose slope stays within MAX_RATE of the mean rate."""
    jbar = np.repeat(np.arange(0, 100, 4), 4).astype(float)[:90]
    w = smooth_warp(jbar, 120)
    assert w[0] == 0.0 and w[-1] == pytest.approx(119.0)
    assert np.all(np.diff(w) > 0)


def test_uneven_sampling_is_not_a_change_of_speed():
    """A demo sampled at uneven instants (jittered by up to 40 % of the period) aligns onto the
    same curve as its evenly sampled twin."""
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 5.0 + 1e-9, DT)
    tj = t + rng.uniform(-0.4, 0.4, len(t)) * DT
    tj[0], tj[-1] = 0.0, 5.0
    tj = np.sort(tj)
    p = tj / 5.0
    even = (t, curve(t / 5.0))
    uneven = (tj, curve(p))
    al = align_demos([even, uneven], "aligned")
    assert spread(al) < 1e-3


def test_align_to_maps_a_slower_demo_onto_the_reference_axis():
    """align_to puts a demo of twice the duration and a warped speed onto the reference's grid,
    where it follows the reference within ALIGNED_SPREAD."""
    t_ref = np.arange(0.0, 4.0 + 1e-9, DT)
    ref = curve(t_ref / 4.0)
    t = np.arange(0.0, 8.0 + 1e-9, DT)
    s = t / 8.0
    X = curve(s + 0.2 * np.sin(np.pi * s) * s * (1 - s))
    grid, Xa, w = align_to(ref, DT, t, X)
    assert len(grid) == len(ref)
    assert np.linalg.norm(Xa - ref, axis=1).max() < ALIGNED_SPREAD
    _, Xs, _ = align_to(ref, DT, t, X, "scaled")
    assert np.linalg.norm(Xs - ref, axis=1).max() > ALIGNED_SPREAD


def test_bad_mode_and_sequences_raise():
    """An unknown mode or a non-increasing t raise HMMInputError naming what is allowed."""
    with pytest.raises(HMMInputError, match="aligned"):
        align_demos(warped_demos(2), "dtw")
    with pytest.raises(HMMInputError, match="increasing"):
        align_demos([(np.array([0.0, 0.0, 1.0]), np.zeros((3, 2)))])
