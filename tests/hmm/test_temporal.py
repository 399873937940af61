"""Temporal statistics from ownership weights, and the PD repair of the joint covariance."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.hmm.temporal import MAX_RHO2, joint_covariance, temporal_stats

EXACT = 1e-12


def test_temporal_stats_by_hand():
    """One state owning t = 0, 1, 2 s with s = 2t: tmu = 1, ttS = 2/3 + dt^2/12, tsS = 4/3."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    X = np.column_stack([2 * t])
    owner = np.zeros((4, 2, 1))
    owner[:3, 0, 0] = 1.0
    owner[3, 1, 0] = 1.0
    tmu, ttS, tsS = temporal_stats(t, X, owner, owner, dt=1.0)
    assert tmu[0, 0] == pytest.approx(1.0, abs=EXACT)
    assert ttS[0, 0] == pytest.approx(2 / 3 + 1 / 12, abs=EXACT)
    assert tsS[0, 0, 0] == pytest.approx(4 / 3, abs=EXACT)
    assert tmu[1, 0] == 3.0 and ttS[1, 0] == pytest.approx(1 / 12)  # one sample spans dt


def test_component_owning_nothing_uses_the_soft_weights():
    """A component without Viterbi samples takes its statistics from the posterior weights."""
    t = np.array([0.0, 1.0, 2.0])
    X = t[:, None]
    owner = np.zeros((3, 2, 1))
    owner[:, 0, 0] = 1.0
    soft = np.zeros((3, 2, 1))
    soft[:, 0, 0] = 1.0
    soft[2, 1, 0] = 1.0
    tmu, _, _ = temporal_stats(t, X, owner, soft, dt=1.0)
    assert tmu[1, 0] == 2.0


def test_joint_covariance_shrinks_tsS_only_where_the_schur_complement_fails():
    """rho^2 = tsS^T ssS^-1 tsS / ttS: kept below MAX_RHO2, untouched otherwise, PD result."""
    ssS = np.array([[[1.0, 0.0], [0.0, 4.0]], [[1.0, 0.0], [0.0, 4.0]]])
    ttS = np.array([1.0, 1.0])
    ok = np.array([0.5, 1.0])  # rho^2 = 0.25 + 0.25 = 0.5
    bad = np.array([1.0, 2.0])  # rho^2 = 1 + 1 = 2: indefinite
    S = joint_covariance(ttS, np.stack([ok, bad]), ssS)
    np.testing.assert_array_equal(S[0, 0, 1:], ok)
    v = S[1, 0, 1:]
    np.testing.assert_allclose(v / np.linalg.norm(v), bad / np.linalg.norm(bad), atol=EXACT)
    assert v @ np.linalg.solve(ssS[1], v) == pytest.approx(MAX_RHO2, rel=1e-12)
    assert np.all(np.linalg.eigvalsh(S) > 0)
