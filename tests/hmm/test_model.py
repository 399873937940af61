"""HMM value: validation naming the field, read-only storage, moment matching."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.hmm import HMM

EXACT = 1e-12  # sums of a few products of O(1) numbers


def two_state(**over) -> dict:
    kw = dict(
        initial=[1.0, 0.0],
        transition=[[0.9, 0.1], [0.0, 1.0]],
        weights=[[1.0], [1.0]],
        means=[[[0.5, 1.0]], [[1.5, 2.0]]],
        covariances=[[[[0.04, 0.01], [0.01, 0.09]]], [[[0.04, 0.0], [0.0, 0.09]]]],
        dt=0.1,
    )
    kw.update(over)
    return kw


def test_valid_model_properties_and_read_only():
    """A valid model reports N, M, D and stores read-only float64 copies."""
    src = two_state()
    m = HMM(**src)
    assert (m.n_states, m.n_gaussians, m.n_dims) == (2, 1, 1)
    assert m.means.dtype == np.float64 and not m.means.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        m.transition[0, 0] = 0.5


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("initial", [0.5, 0.6]),
        ("transition", [[0.9, 0.1], [0.1, 0.9]]),  # not left-to-right
        ("transition", [[0.9, 0.2], [0.0, 1.0]]),  # row sum
        ("weights", [[0.5], [1.0]]),
        ("means", [[[0.5, np.nan]], [[1.5, 2.0]]]),
        ("covariances", [[[[0.04, 0.5], [0.5, 0.09]]], [[[0.04, 0.0], [0.0, 0.09]]]]),  # not PD
        ("covariances", [[[[0.04, 0.01], [0.0, 0.09]]], [[[0.04, 0.0], [0.0, 0.09]]]]),  # asym
        ("dt", 0.0),
    ],
)
def test_invalid_fields_raise_value_error_naming_the_field(field, value):
    """Each invalid field raises a ValueError whose message names that field."""
    with pytest.raises(ValueError, match=field):
        HMM(**two_state(**{field: value}))


def test_skipping_a_state_is_rejected():
    """a_ij with j > i + 1 is not left-to-right."""
    A = np.array([[0.8, 0.1, 0.1], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]])
    kw = dict(
        initial=[1, 0, 0],
        transition=A,
        weights=np.ones((3, 1)),
        means=np.zeros((3, 1, 2)),
        covariances=np.tile(np.eye(2), (3, 1, 1, 1)),
        dt=0.01,
    )
    with pytest.raises(ValueError, match="left-to-right"):
        HMM(**kw)


def test_state_gaussians_moment_matching_by_hand():
    """Two equal-weight 1-D components at +-1 with variance 1: mean 0, variance 1 + 1 = 2."""
    m = HMM(
        initial=[1.0],
        transition=[[1.0]],
        weights=[[0.5, 0.5]],
        means=[[[0.0, -1.0], [0.0, 1.0]]],
        covariances=[[np.eye(2), np.eye(2)]],
        dt=0.01,
    )
    mu, Sigma = m.state_gaussians()
    np.testing.assert_allclose(mu, [[0.0, 0.0]], atol=EXACT)
    np.testing.assert_allclose(Sigma, [[[1.0, 0.0], [0.0, 2.0]]], atol=EXACT)
