"""The states' borders moved to where the blend of lines fits the demonstrations best
(``kinteach.hmm.borders``): the residual is the lines' least-squares one, it falls, a border
finds a corner, and the 5-state synthetic set meets issue 12's 5 mm only with the step."""

from __future__ import annotations

import sys

import numpy as np

from kinteach.demo.warped import warped_s_demos
from kinteach.hmm import generate, learn
from kinteach.hmm.align import align_demos
from kinteach.hmm.blend import segment_bounds, smooth_weights
from kinteach.hmm.borders import blend_residual, fitted_borders
from kinteach.hmm.lines import blended_lines

PHASE = np.linspace(0.0, 1.0, 501)


def corner(n: int = 1001):
    """A 2-D motion along two straight lines meeting at t = 3 s, over 10 s."""
    t = np.linspace(0.0, 10.0, n)
    S = np.column_stack([np.minimum(t, 3.0), np.maximum(t - 3.0, 0.0) * 0.5])
    return t, S, np.ones(n)


def test_residual_is_the_blended_lines_fit():
    """blend_residual equals the weighted squared residual of blended_lines' own fit."""
    t, S, w = corner()
    rng = np.random.default_rng(0)
    S = S + 0.01 * rng.standard_normal(S.shape)
    w = rng.uniform(0.5, 2.0, len(t))
    lo, hi = np.array([0.0, 2.5, 6.0]), np.array([2.5, 6.0, 10.0])
    tmu, ttS = 0.5 * (lo + hi), (hi - lo) ** 2 / 12.0
    zeta = smooth_weights(t, *segment_bounds(tmu, ttS))
    y, beta, _ = blended_lines(t, S, w, zeta, tmu, np.zeros(2))
    fit = np.einsum(
        "ni,nid->nd", zeta, y[None] + beta[None] * (t[:, None, None] - tmu[None, :, None])
    )
    expected = float(w @ ((S - fit) ** 2).sum(axis=1))
    assert np.isclose(blend_residual(t, S, w, lo, hi), expected, rtol=1e-9)


def test_a_border_moves_to_the_corner_and_the_residual_falls():
    """Two states meeting at 5 s on a motion with its corner at 3 s: the border moves to
    within 0.5 s of the corner, the residual falls by more than half; the first start and the
    last end stay."""
    t, S, w = corner()
    lo, hi = np.array([0.0, 5.0]), np.array([5.0, 10.0])
    lo2, hi2 = fitted_borders(t, S, w, lo, hi)
    assert abs(hi2[0] - 3.0) < 0.5, hi2
    assert lo2[1] == hi2[0] and lo2[0] == 0.0 and hi2[-1] == 10.0
    assert blend_residual(t, S, w, lo2, hi2) < 0.5 * blend_residual(t, S, w, lo, hi)


def test_five_states_meet_5_mm_on_the_synthetic_set_only_with_fitted_borders(monkeypatch):
    """Issue 12's synthetic set at 5 states (the benchmark's): the default primitive is within
    5 mm RMS of the demos' aligned mean; with EM's borders kept (the step switched off) it is
    not (measured 4.74 and 5.02 mm)."""
    aligned = align_demos(warped_s_demos(5, seed=0, dt=0.01), "aligned")

    def on_phase(t, X):
        u = (t - t[0]) / (t[-1] - t[0])
        return np.column_stack([np.interp(PHASE, u, x) for x in X.T])

    ref = np.mean([on_phase(u, X) for u, X in aligned.sequences], axis=0)

    def rms() -> float:
        model, _ = learn(list(aligned.sequences), 5, joint_time=True, tol=1e-4)
        g = generate(model)
        return float(np.sqrt(np.mean(np.sum((on_phase(g.t, g.mean) - ref) ** 2, axis=1))))

    with_step = rms()
    monkeypatch.setattr(
        sys.modules["kinteach.hmm.batch"], "fitted_borders", lambda t, S, w, lo, hi: (lo, hi)
    )
    without = rms()
    assert with_step <= 5e-3 < without, (with_step, without)
