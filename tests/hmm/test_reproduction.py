"""A primitive reproduces differently timed demonstrations: close, smooth, better with more
states (the claims of ``benchmarks/reproduction.py``, on a small set), with raw time and eq. 1
as the control that fails them."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.demo.warped import warped_s_demos
from kinteach.hmm import generate, learn
from kinteach.hmm.align import align_demos

PHASE = np.linspace(0.0, 1.0, 301)
#: m: RMS of the default (aligned, smooth) 7-state primitive from the demos' aligned mean on
#: this set (measured 3.3 mm for the benchmark's larger set; 1.5x margin for the smaller one).
RMS_7 = 6e-3
#: The generated mean's peak speed over the demos' (issue 12's target).
PEAK_SPEED = 1.2


def on_phase(t, X):
    u = (t - t[0]) / (t[-1] - t[0])
    return np.column_stack([np.interp(PHASE, u, x) for x in X.T])


def peak_speed(t, X, k: int = 5):
    ker = np.ones(k) / k
    Xs = np.column_stack([np.convolve(x, ker, mode="valid") for x in X.T])
    V = np.gradient(Xs, t[k // 2 : k // 2 + len(Xs)], axis=0)
    return float(np.linalg.norm(V, axis=1).max())


@pytest.fixture(scope="module")
def data():
    seqs = warped_s_demos()
    aligned = align_demos(seqs, "aligned")
    ref = np.mean([on_phase(u, X) for u, X in aligned.sequences], axis=0)
    v_demo = np.mean([peak_speed(t, X) for t, X in seqs])
    return seqs, aligned, ref, v_demo


def rms(g, ref) -> float:
    return float(np.sqrt(np.mean(np.sum((on_phase(g.t, g.mean) - ref) ** 2, axis=1))))


def test_aligned_smooth_primitive_follows_its_demos_and_raw_eq1_does_not(data):
    """7 states: aligned and smooth, within RMS_7 of the demos' aligned mean and at most
    PEAK_SPEED times their peak speed; the control, raw time with eq. 1 (what kinteach did
    before), misses both (measured 45 mm and 2.8x on the benchmark's set)."""
    seqs, aligned, ref, v_demo = data
    model, _ = learn(list(aligned.sequences), 7, joint_time=True, tol=1e-4)
    g = generate(model)
    assert rms(g, ref) < RMS_7
    assert peak_speed(g.t, g.mean) < PEAK_SPEED * v_demo
    raw, _ = learn(seqs, 7, blend="eq1")
    g0 = generate(raw)
    assert rms(g0, ref) > 3 * RMS_7
    assert peak_speed(g0.t, g0.mean) > PEAK_SPEED * v_demo


def test_more_states_are_never_worse(data):
    """5, 10 and 20 aligned states: the RMS falls with every step."""
    _, aligned, ref, _ = data
    errs = []
    for N in (5, 10, 20):
        model, _ = learn(list(aligned.sequences), N, joint_time=True, tol=1e-4)
        errs.append(rms(generate(model), ref))
    assert errs[0] > errs[1] > errs[2], errs
