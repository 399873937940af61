"""The per-state phase of [Saveriano2015] III-A: tau along Viterbi runs, derived phases."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.hmm import learn
from kinteach.hmm.phase import derived_phase, phase_of_path

EXACT = 1e-12


def test_phase_of_path_by_hand():
    """Two sequences: runs of 4, 2 and of 1, 3 samples give tau = (k + 1/2) / n in each run."""
    path = np.array([0, 0, 0, 0, 1, 1, 0, 1, 1, 1])
    tau = phase_of_path(path, np.array([6, 4]))
    expect = [0.125, 0.375, 0.625, 0.875, 0.25, 0.75, 0.5, 1 / 6, 0.5, 5 / 6]
    np.testing.assert_allclose(tau, expect, atol=EXACT)


def test_derived_phase_of_a_uniform_run():
    """A state of seconds Gaussian tmu 2 s, ttS 1/3 s^2 (a uniform run of 2 s) and tsS 0.1 s m:
    tau_mu 1/2, tau_tau S 1/12, tau_s S = tsS / L = 0.05 m."""
    mu = np.array([[2.0, 0.3]])
    S = np.array([[[1 / 3, 0.1], [0.1, 0.2]]])
    pm, pS = derived_phase(mu, S)
    np.testing.assert_allclose(pm, [[0.5, 0.3]], atol=EXACT)
    np.testing.assert_allclose(pS, [[[1 / 12, 0.05], [0.05, 0.2]]], atol=EXACT)


def test_learned_phase_of_demos_that_differ_in_speed_per_state():
    """Two demos of a ramp, one slow in its first half and the other in its second: in seconds
    the states' time-space slopes mix both speeds, on the phase each state's slope is its part
    of the ramp (0.5 m over one unit of phase) in both."""
    t1 = np.linspace(0.0, 3.0, 301)
    x1 = np.where(t1 < 2.0, 0.25 * t1, 0.5 + 0.5 * (t1 - 2.0))  # slow, then fast
    t2 = np.linspace(0.0, 3.0, 301)
    x2 = np.where(t2 < 1.0, 0.5 * t2, 0.5 + 0.25 * (t2 - 1.0))  # fast, then slow
    model, _ = learn([(t1, x1), (t2, x2)], 2)
    slope = model.phase_covariances[:, 0, 0, 1] / model.phase_covariances[:, 0, 0, 0]
    assert slope == pytest.approx([0.5, 0.5], abs=0.03)
