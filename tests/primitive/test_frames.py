"""Multi-frame dims and the rotation-vector orientation representation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.primitive.frames import (
    frame_dims,
    rotation_vectors,
    rotations_from_vectors,
    split_frames,
)

ROT_TOL = 1e-9  # round trip of rotations through rotation vectors (float rounding)


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_split_frames_indexes_each_triple() -> None:
    """Positions and orientations of each frame are found by name, in order of appearance."""
    dims = frame_dims({"r_hand": "pose", "r_elbow": "position", "torso": "orientation"})
    assert dims[:6] == ("r_hand.x", "r_hand.y", "r_hand.z", "r_hand.rx", "r_hand.ry", "r_hand.rz")
    parts = split_frames(dims)
    assert parts == {"r_hand": ((0, 1, 2), (3, 4, 5)), "r_elbow": ((6, 7, 8), None),
                     "torso": (None, (9, 10, 11))}  # fmt: skip
    assert split_frames(("q1", "q2")) == {}


def test_incomplete_triple_is_an_input_error() -> None:
    """A frame with x and y but no z is refused, naming the missing dim."""
    with pytest.raises(InputError, match="r_hand.z"):
        split_frames(("r_hand.x", "r_hand.y"))


def test_rotation_through_pi_stays_continuous() -> None:
    """A demo turning from 0.8 pi to 1.2 pi about the reference's z axis gives rotation vectors
    without a jump (|phi| passes pi) that map back to the same rotations."""
    a = np.linspace(0.8 * math.pi, 1.2 * math.pi, 81)
    R0 = _rz(0.3) @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    R = np.array([R0 @ _rz(x) for x in a])
    Phi = rotation_vectors(R, R0)
    step = np.linalg.norm(np.diff(Phi, axis=0), axis=1)
    assert step.max() < 2.0 * (a[1] - a[0])  # no 2 pi jump
    assert np.max(np.linalg.norm(Phi, axis=1)) > math.pi
    assert np.allclose(rotations_from_vectors(Phi, R0), R, atol=ROT_TOL)


def test_generated_orientations_are_rotations() -> None:
    """Any (e.g. regressed, averaged) rotation vector gives an orthonormal R with det +1."""
    rng = np.random.default_rng(0)
    Phi = 3.0 * rng.standard_normal((50, 3))
    R = rotations_from_vectors(Phi, np.eye(3))
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)


def test_demo_from_joints_is_forward_kinematics() -> None:
    """frames_demo_from_joints: positions equal FK, orientation vectors are 0 at home."""
    import pinocchio as pin

    from kinteach.primitive.frames import frames_demo_from_joints
    from kinteach.robot import load_robot

    robot = load_robot("justin19")
    t = np.array([0.0, 0.01])
    Q = np.stack([robot.home, robot.home + 0.1])
    d = frames_demo_from_joints(robot, t, Q, {"r_hand": "pose", "torso": "orientation"})
    assert d.columns == frame_dims({"r_hand": "pose", "torso": "orientation"})
    assert np.allclose(d.data[0, 3:], 0.0, atol=1e-12)
    model, data = robot.pinocchio()
    pin.framesForwardKinematics(model, data, Q[1])
    assert np.allclose(d.data[1, :3], data.oMf[robot.frame_id(model, "r_hand")].translation)
