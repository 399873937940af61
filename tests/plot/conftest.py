"""Fixtures for the plot tests: primitives built directly from the dataclasses.

The primitive is a hand-made 7-state model of the shipped pick demos: each demo cut into 7 equal
time segments, each state's Gaussian the mean and covariance of its segments' [t, x, y, z]
samples. It does not need the learner, only ``kinteach.hmm.HMM`` and ``Primitive``; the
pictures draw its mean with the real ``kinteach.hmm.generate``.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.demo.readers import read_demo
from kinteach.hmm.model import HMM
from kinteach.primitive import Primitive
from kinteach.resources import data_dir

N_STATES = 7
DT = 0.01  # s, the demos' sample period


def segment_model(demos, n_states: int = N_STATES) -> HMM:
    """Equal-time-segment Gaussians over [t, s] with a left-to-right chain of matching stay."""
    parts = [[] for _ in range(n_states)]
    for d in demos:
        t = d.t - d.t[0]
        cut = np.minimum((t / (t[-1] + 1e-9) * n_states).astype(int), n_states - 1)
        for i in range(n_states):
            parts[i].append(np.column_stack([t[cut == i], d.data[cut == i]]))
    O = [np.concatenate(p) for p in parts]
    mu = np.array([o.mean(axis=0) for o in O])  # (N, 1+D)
    Sigma = np.array([np.cov(o.T) + 1e-8 * np.eye(o.shape[1]) for o in O])
    stay = np.array([o.shape[0] / len(demos) for o in O])  # samples per state
    A = np.zeros((n_states, n_states))
    for i in range(n_states - 1):
        A[i, i], A[i, i + 1] = 1 - 1 / stay[i], 1 / stay[i]
    A[-1, -1] = 1.0
    pi = np.eye(n_states)[0]
    return HMM(pi, A, np.ones((n_states, 1)), mu[:, None], Sigma[:, None], DT)


@pytest.fixture(scope="session")
def pick_demos():
    """The first five shipped pick demos."""
    return [read_demo(p) for p in sorted((data_dir("demos") / "pick").glob("*.csv"))[:5]]


@pytest.fixture(scope="session")
def pick_primitive(pick_demos):
    """A revision-1 x,y,z primitive of the pick demos."""
    return Primitive(segment_model(pick_demos), ("x", "y", "z"), units=("m", "m", "m"), name="pick")
