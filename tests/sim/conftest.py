"""Shared fixtures of the closed-loop tests: the LWR and small learned line primitives."""

from __future__ import annotations

import numpy as np
import pytest

LINE_DURATION_S = 1.0  # s, the synthetic demos' length (keeps every test run short)


def home_ee_position(robot_name: str = "lwr4", frame: str = "ee") -> np.ndarray:
    """The frame's world position at the robot's home configuration [m]."""
    import pinocchio as pin

    from kinteach.robot import load_robot

    robot = load_robot(robot_name)
    model, data = robot.pinocchio()
    pin.framesForwardKinematics(model, data, robot.home)
    return data.oMf[robot.frame_id(model, frame)].translation.copy()


def line_primitive(p0, p1, *, duration=LINE_DURATION_S, states=4, frame="ee", seed=0):
    """A primitive learned with kinteach.hmm.learn from 3 noisy min-jerk lines p0 -> p1."""
    from kinteach.hmm import learn
    from kinteach.primitive import Primitive

    rng = np.random.default_rng(seed)
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    seqs = []
    for _ in range(3):
        t = np.arange(0.0, duration + 1e-9, 0.01)  # (T,)
        s = t / duration
        h = 10 * s**3 - 15 * s**4 + 6 * s**5  # min-jerk phase
        X = p0 + h[:, None] * (p1 - p0) + 2e-4 * rng.standard_normal((t.size, 3))
        seqs.append((t, X))
    model, _ = learn(seqs, states, rng=np.random.default_rng(seed))
    return Primitive(model, ("x", "y", "z"), frame=frame, units=("m", "m", "m"), name="line")


@pytest.fixture(scope="session")
def ee_home() -> np.ndarray:
    return home_ee_position()


@pytest.fixture(scope="session")
def moving_primitive(ee_home):
    """The EE moves 8 cm in 1 s from its home position."""
    return line_primitive(ee_home, ee_home + np.array([0.05, 0.05, 0.04]))


@pytest.fixture(scope="session")
def still_primitive(ee_home):
    """The EE holds its home position (a degenerate line of length 0.1 mm)."""
    return line_primitive(ee_home, ee_home + np.array([0.0, 0.0, 1e-4]))


@pytest.fixture(scope="session")
def recipes():
    """This module, for tests that call its recipes with their own arguments (a conftest
    cannot be imported by name: another folder's conftest may hold the name)."""
    import sys

    return sys.modules[__name__]
