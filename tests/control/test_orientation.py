"""Tests of kinteach.control.orientation (hand-written SO(3) log, exp and orientation error)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinteach.control.orientation import (
    orientation_error,
    rotation_angle_axis,
    rotation_exp,
    rotation_log,
)

LOG = 1e-9  # log map accuracy incl. angles within 1e-9 of pi (axis from the symmetric part)


def _random_rotvecs(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    angle = rng.uniform(0, np.pi, n)
    angle[::5] = np.pi - 10.0 ** -rng.uniform(3, 12, angle[::5].size)  # near pi
    angle[1::5] = 10.0 ** -rng.uniform(3, 12, angle[1::5].size)  # near 0
    return v * angle[:, None]


def test_log_inverts_scipy_rotations() -> None:
    """rotation_log(exp(phi)) = phi (up to the sign ambiguity at pi), angle in [0, pi]."""
    for phi in _random_rotvecs(np.random.default_rng(0), 2000):
        E = Rotation.from_rotvec(phi).as_matrix()
        r = rotation_log(E)
        theta, a = rotation_angle_axis(E)
        assert 0.0 <= theta <= np.pi and np.linalg.norm(a) == pytest.approx(1.0)
        err = min(np.linalg.norm(r - phi), np.linalg.norm(r + phi))
        assert err <= LOG
        if np.linalg.norm(phi) < 3.0:
            assert np.linalg.norm(r - phi) <= LOG


def test_exp_matches_scipy_and_pi_and_identity() -> None:
    """rotation_exp equals scipy's; exact pi and 0 rotations give angle pi and a zero vector."""
    for phi in _random_rotvecs(np.random.default_rng(1), 200):
        np.testing.assert_allclose(
            rotation_exp(phi), Rotation.from_rotvec(phi).as_matrix(), atol=1e-12
        )
    theta, a = rotation_angle_axis(np.diag([1.0, -1.0, -1.0]))
    assert theta == pytest.approx(np.pi) and abs(a[0]) == pytest.approx(1.0)
    np.testing.assert_array_equal(rotation_log(np.eye(3)), np.zeros(3))


def test_orientation_error_rotates_towards_the_reference() -> None:
    """exp(orientation_error(R, R_d)) R = R_d: the error is the world-frame correction."""
    rng = np.random.default_rng(2)
    for _ in range(100):
        R = Rotation.random(random_state=rng).as_matrix()
        R_d = Rotation.random(random_state=rng).as_matrix()
        np.testing.assert_allclose(rotation_exp(orientation_error(R, R_d)) @ R, R_d, atol=1e-9)
