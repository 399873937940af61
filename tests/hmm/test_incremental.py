"""Refinement with a forgetting factor: eta = 0 / 1 / in between, selective window update."""

from __future__ import annotations

import numpy as np
import pytest
from hmm_demos import make_demos

from kinteach.hmm import generate, learn, refine
from kinteach.hmm.blend import segment_bounds
from kinteach.hmm.em import ridge
from kinteach.hmm.incremental import _refit
from kinteach.hmm.segments import refit_segments


def model_bounds(model):
    mu, Sigma = model.state_gaussians()
    return segment_bounds(mu[:, 0], Sigma[:, 0, 0])[0]


UNCHANGED = 1e-6  # m: eta = 0 must leave the generated trajectory as it was
GOAL_MM = 3e-3  # m: eta = 1 reaches the new goal within a few mm
PROPORTION = 0.15  # allowed error of the fraction of the goal shift (expected: eta)
BEFORE_TOUCH = 1e-3  # m: what a mid-state touch may change before it (issue 12 item 4)


@pytest.fixture(scope="module")
def primitive():
    model, _ = learn(make_demos(20, n_demos=5, samples=400), 6)
    return model


def corrected(model, shift_y: float, seed: int = 0):
    """The executed trajectory with a smooth correction growing to ``shift_y`` [m] in y at the
    end (inside the tube, as a teacher would push), plus 0.5 mm noise: a new demo on the
    primitive's own time axis."""
    g = generate(model)
    s = (g.t / g.t[-1])[:, None]
    ramp = 10 * s**3 - 15 * s**4 + 6 * s**5
    noise = 5e-4 * np.random.default_rng(seed).standard_normal(g.mean.shape)
    return g, g.t, g.mean + ramp * np.array([0.0, shift_y, 0.0]) + noise


def test_eta_zero_leaves_the_model_unchanged_and_the_drift_it_avoids(primitive):
    """eta = 0 returns the same parameters (generated mean unchanged <= 1e-6 m). Weighted EM on
    the generated trajectory alone is not a fixpoint: the mean drifts and the variance (the
    tube) shrinks, because the generated mean is smoother than the demos; the rule avoids it."""
    g, t, X = corrected(primitive, 0.01)
    m0, rep = refine(primitive, t, X, eta=0.0)
    assert rep.updated_states == () and rep.iterations == 0
    g0 = generate(m0)
    assert len(g0.t) == len(g.t)
    assert np.abs(g0.mean - g.mean).max() <= UNCHANGED
    drifted, _ = _refit(primitive, t, X, 0.0, np.ones(6, bool), None, 50, 1e-6)
    gd = generate(drifted)
    n = min(len(gd.t), len(g.t))
    drift = np.abs(gd.mean[:n] - g.mean[:n]).max()
    shrink = (gd.var[:n] / g.var[:n]).mean()
    # measured on these data: drift ~ 1.7 mm, variance down to ~ 15 % (the tube collapses)
    assert drift > 5e-4 and shrink < 0.5


def test_eta_one_follows_the_new_demo(primitive):
    """eta = 1: the generated goal is within a few mm of the new demo's goal."""
    g, t, X = corrected(primitive, 0.01)
    m1, rep = refine(primitive, t, X, eta=1.0)
    assert np.linalg.norm(generate(m1).mean[-1] - X[-1]) < GOAL_MM
    assert len(rep.updated_states) == 6 and not rep.fell


@pytest.mark.parametrize("eta", [0.3, 0.6])
def test_goal_moves_in_proportion_to_eta(primitive, eta):
    """0 < eta < 1: goal ~ (1 - eta) old + eta new (fraction of the shift within 0.15)."""
    g, t, X = corrected(primitive, 0.01)
    m, rep = refine(primitive, t, X, eta=eta)
    new_goal = generate(m).mean[-1]
    fraction = (new_goal[1] - g.mean[-1, 1]) / (X[-1, 1] - g.mean[-1, 1])
    assert fraction == pytest.approx(eta, abs=PROPORTION)
    assert not rep.fell


def test_states_before_the_window_keep_their_parameters_bitwise(primitive):
    """With a window on the last part, the states whose segments end before it keep means,
    covariances and A rows bitwise; the refit ones are reported; pi stays e_1."""
    g, t, X = corrected(primitive, 0.01)
    bounds = model_bounds(primitive)
    window = (0.7 * g.t[-1], g.t[-1])
    m, rep = refine(primitive, t, X, eta=0.6, window=window)
    before = np.flatnonzero(bounds[1:] <= window[0])
    assert before.size and rep.window == window
    assert set(rep.updated_states).isdisjoint(before)
    for i in before:
        for name in ("means", "covariances"):
            assert np.array_equal(getattr(m, name)[i], getattr(primitive, name)[i]), name
        assert m.transition[i, i] == primitive.transition[i, i]
    assert m.initial[0] == 1.0


@pytest.mark.parametrize("start", [0.1, 0.3, 0.45, 0.5, 0.535, 0.7, 0.85])
def test_correction_starts_at_the_touch_not_at_the_next_state(primitive, start):
    """A window starting in the middle of a state (issue 12 item 4): the motion before t0
    moves by less than BEFORE_TOUCH (measured: 0, to round-off); 0.3 s after t0 it has moved
    toward the demo by more than 5 % of the gap (measured 6-61 %, the slowest when the touch
    falls in a transition between two long states); the goal moves by about eta of the
    correction; it gains no steps (its largest sample-to-sample change stays within 1.2x the
    old motion's and the demo's; measured 0.64-1.05x)."""
    g = generate(primitive)
    t0 = start * g.t[-1]
    s = np.clip((g.t - t0) / 0.6, 0.0, 1.0)[:, None]  # the teacher's push builds up in 0.6 s
    ramp = 10 * s**3 - 15 * s**4 + 6 * s**5
    shift = 0.15  # m, a correction far larger than the states' spread
    X = g.mean + shift * ramp * np.array([0.0, 1.0, 0.0])
    m, rep = refine(primitive, g.t, X, eta=0.9, window=(t0, g.t[-1]))
    gm = generate(m)
    n = min(len(gm.t), len(g.t))
    before = g.t[:n] < t0
    assert np.abs(gm.mean[:n][before] - g.mean[:n][before]).max() < BEFORE_TOUCH
    k = int(np.searchsorted(g.t, t0 + 0.3))
    gap = X[k, 1] - g.mean[k, 1]
    assert gm.mean[k, 1] - g.mean[k, 1] > 0.05 * gap
    step = np.abs(np.diff(gm.mean, axis=0)).max()
    assert step <= 1.2 * max(
        np.abs(np.diff(g.mean, axis=0)).max(), np.abs(np.diff(X, axis=0)).max()
    )
    assert (gm.mean[-1, 1] - g.mean[-1, 1]) / shift == pytest.approx(0.9, abs=PROPORTION)


def mid_state_touch(model):
    """A 15 cm correction building up in 0.6 s from a touch in the middle of state 3."""
    g = generate(model)
    bounds = model_bounds(model)
    t0 = 0.5 * (bounds[3] + bounds[4])
    s = np.clip((g.t - t0) / 0.6, 0.0, 1.0)[:, None]
    X = g.mean + 0.15 * (10 * s**3 - 15 * s**4 + 6 * s**5) * np.array([0.0, 1.0, 0.0])
    return g, t0, X


@pytest.mark.parametrize("split", [True, False])
def test_split_is_what_starts_the_correction_at_the_touch(primitive, split):
    """The control of the test above: without the split (the state holding the touch kept, the
    rule it replaces), the motion 0.3 s after a mid-state touch has not moved toward the demo
    (< 2 % of the gap); with it, it has (> 5 %)."""
    g, t0, X = mid_state_touch(primitive)
    r = ridge(np.vstack([X, g.mean]), np.ones(2 * len(X)))
    fit = refit_segments(primitive, g.t, X, g.t, g.mean, 0.9, (t0, g.t[-1]), r, split=split)
    gm = generate(fit.model)
    k = int(np.searchsorted(g.t, t0 + 0.3))
    moved = (gm.mean[k, 1] - g.mean[k, 1]) / (X[k, 1] - g.mean[k, 1])
    assert (moved > 0.05) if split else (abs(moved) < 0.02)
    assert bool(fit.split) == split


def test_window_outside_every_state_changes_nothing(primitive):
    """A window past the end of the primitive updates no state."""
    g, t, X = corrected(primitive, 0.01)
    m, rep = refine(primitive, t, X, eta=0.5, window=(100.0, 101.0))
    assert m is primitive and rep.updated_states == ()


@pytest.mark.parametrize("eta", [-0.1, 1.5, float("nan")])
def test_eta_outside_unit_interval_raises_value_error(primitive, eta):
    """eta must be in [0, 1]."""
    g, t, X = corrected(primitive, 0.01)
    with pytest.raises(ValueError, match="eta"):
        refine(primitive, t, X, eta=eta)


def test_demo_at_another_rate_is_resampled(primitive):
    """A demo sampled at half the model's period is resampled onto the model's dt."""
    g, t, X = corrected(primitive, 0.01)
    tf = np.arange(0, t[-1], primitive.dt / 2)
    Xf = np.column_stack([np.interp(tf, t, x) for x in X.T])
    m, _ = refine(primitive, tf + 5.0, Xf, eta=1.0)
    assert m.dt == primitive.dt
    assert np.linalg.norm(generate(m).mean[-1] - X[-1]) < GOAL_MM


@pytest.mark.parametrize("eta", [0.3, 0.6, 0.9])
def test_large_correction_moves_the_goal_in_proportion(primitive, eta):
    """A correction far outside the states' spatial spread (15 cm against mm-sized Gaussians):
    the default temporal alignment still moves the goal by about eta of the correction."""
    g, t, X = corrected(primitive, 0.15)
    m, rep = refine(primitive, t, X, eta=eta)
    fraction = (generate(m).mean[-1, 1] - g.mean[-1, 1]) / (X[-1, 1] - g.mean[-1, 1])
    assert fraction == pytest.approx(eta, abs=PROPORTION)


def test_spatial_alignment_fails_on_large_corrections(primitive):
    """The measured reason for the default: IV-C's spatial EM alignment barely moves the goal
    for a correction far outside the states' spatial spread."""
    g, t, X = corrected(primitive, 0.15)
    fractions = []
    for alignment in ("spatial", "temporal"):
        m, _ = refine(primitive, t, X, eta=0.6, alignment=alignment)
        fractions.append((generate(m).mean[-1, 1] - g.mean[-1, 1]) / (X[-1, 1] - g.mean[-1, 1]))
    assert fractions[0] < fractions[1] - 0.1


def test_three_refinements_reach_a_new_goal_geometrically(primitive):
    """Repeated refinements toward the same new goal: the residual shrinks about as (1-eta)^k
    (a-goal's mechanism, seed 000 Fig. 3)."""
    g, t, X = corrected(primitive, 0.15)
    target = X[-1]
    m = primitive
    residuals = []
    for _ in range(3):
        gk = generate(m)
        Xk = gk.mean + (target - gk.mean[-1]) * (gk.t / gk.t[-1])[:, None] ** 3
        m, _ = refine(m, gk.t, Xk, eta=0.7)
        residuals.append(float(np.linalg.norm(generate(m).mean[-1] - target)))
    assert residuals[0] < 0.45 * 0.15 and residuals[2] < 0.1 * residuals[0] + 0.003


def test_kept_dims_keep_their_motion_and_tube(primitive):
    """dims=[x, y] updates x and y only: z keeps its generated motion and its tube (to
    round-off: the refit states keep their timing and z's line and spread), while y still
    follows the correction."""
    g = generate(primitive)
    s = (g.t / g.t[-1])[:, None]
    ramp = 10 * s**3 - 15 * s**4 + 6 * s**5
    X = g.mean + ramp * np.array([0.0, 0.10, 0.05])  # the demo also moved z: not to be learned
    m, _ = refine(primitive, g.t, X, eta=0.8, dims=[True, True, False])
    g2 = generate(m)
    assert np.abs(g2.mean[:, 2] - g.mean[:, 2]).max() < 1e-9
    np.testing.assert_allclose(g2.var[:, 2], g.var[:, 2], rtol=1e-9)
    assert (g2.mean[-1, 1] - g.mean[-1, 1]) / 0.10 == pytest.approx(0.8, abs=PROPORTION)
    with pytest.raises(ValueError, match="dims must be 3 booleans"):
        refine(primitive, g.t, X, eta=0.8, dims=[True, False])
