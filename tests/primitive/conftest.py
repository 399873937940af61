from __future__ import annotations

import numpy as np
import pytest

from kinteach.hmm.model import HMM
from kinteach.primitive import Primitive


def small_model() -> HMM:
    """Two states over [t, x, y] with awkward floats (to test bit-exact round trips)."""
    means = np.array([[[1.0 / 3.0, 0.1, -0.2]], [[2.0 + 1e-13, 0.7, 0.35]]])
    cov = np.array(
        [
            [[[0.1, 0.01, 0.0], [0.01, 0.02, 0.001], [0.0, 0.001, 0.03]]],
            [[[0.2, -0.01, 0.0], [-0.01, 0.05, 0.0], [0.0, 0.0, 0.04]]],
        ]
    )
    A = np.array([[0.99, 0.01], [0.0, 1.0]])
    return HMM(
        initial=[1.0, 0.0],
        transition=A,
        weights=np.ones((2, 1)),
        means=means,
        covariances=cov,
        dt=0.01,
    )


@pytest.fixture
def prim() -> Primitive:
    return Primitive(
        model=small_model(),
        dims=("x", "y"),
        frame="ee",
        units=("m", "m"),
        name="small",
        provenance={"command": "test", "seed": 3},
    )
