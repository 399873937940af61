"""kinteach.sim.multiframe: frame references -> joint reference, tube radii, smoothing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.sim.multiframe import (
    DEFAULT_EPS_T,
    Task,
    multiframe_references,
    smooth_path,
    track_frames,
)

IK_TOL_M = 1e-4  # reachable targets: the weighted Newton steps meet them to well below this


@pytest.fixture(scope="module")
def lwr():
    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, _data = robot.pinocchio()
    return robot, model


def _fk(model, q, fid):
    import pinocchio as pin

    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy()


def test_track_frames_meets_reachable_targets(lwr) -> None:
    """Positions of the ee and orientations of the elbow taken from a known joint path are met
    at every sample from the home start, and the residual says so."""
    robot, model = lwr
    T = 15
    s = np.linspace(0.0, 1.0, T)[:, None]
    Q_true = robot.home + 0.3 * np.sin(np.pi * s) * np.linspace(0.2, 1.0, model.nq)  # (T, nq)
    ee, elbow = robot.frame_id(model, "ee"), robot.frame_id(model, "elbow")
    P = np.array([_fk(model, q, ee)[0] for q in Q_true])  # (T, 3)
    R = np.array([_fk(model, q, elbow)[1] for q in Q_true])  # (T, 3, 3)
    tasks = [Task("ee", ee, P, None), Task("elbow", elbow, None, R)]
    Q, res = track_frames(model, tasks, robot.home, dt=0.05, iterations=20)
    assert Q.shape == (T, model.nq) and res.shape == (T,)
    for k in range(T):
        p, Rk = _fk(model, Q[k], ee)[0], _fk(model, Q[k], elbow)[1]
        assert np.linalg.norm(p - P[k]) < IK_TOL_M
        assert np.linalg.norm(Rk - R[k]) < 10 * IK_TOL_M
    assert np.all(model.lowerPositionLimit - 1e-12 <= Q)
    assert np.all(model.upperPositionLimit + 1e-12 >= Q)


def test_smooth_path_is_zero_phase_and_keeps_constants() -> None:
    """A constant path is unchanged; a step is smoothed symmetrically about its time (no lag);
    a zero std or a path of two samples is returned as it is."""
    dt = 0.01
    Q = np.full((200, 2), 0.7)
    np.testing.assert_allclose(smooth_path(Q, dt), Q, atol=1e-15)
    step = np.zeros((200, 1))
    step[100:] = 1.0
    y = smooth_path(step, dt, 0.05)[:, 0]
    assert 0.0 < y[99] < 0.5 < y[100] < 1.0  # smoothed, centred between samples 99 and 100
    np.testing.assert_allclose(y[100 - 30 : 100], 1.0 - y[100 + 29 : 99 : -1], atol=1e-12)
    assert smooth_path(step, dt, 0.0) is step
    short = step[:2]
    assert smooth_path(short, dt) is short


def test_a_single_frame_primitive_gives_its_reference_and_eq4_radius(lwr, moving_primitive) -> None:
    """kind "single"; the track's positions are the generated mean, its radius eq. 4 made
    scalar (3 sqrt(trace var) + eps); the joint reference starts where FK meets the mean."""
    from kinteach.hmm import generate

    robot, model = lwr
    refs = multiframe_references(robot, model, moving_primitive, 1e-3)
    assert refs.kind == "single" and [tr.name for tr in refs.tracks] == ["ee"]
    tr = refs.track("ee")
    assert refs.track("elbow") is None and tr.rotations is None and tr.radius_r is None
    traj = generate(moving_primitive.model)
    np.testing.assert_allclose(tr.positions[0], traj.mean[0], atol=1e-12)
    np.testing.assert_allclose(tr.positions[-1], traj.mean[-1], atol=1e-9)
    want = 3.0 * np.sqrt(traj.var.sum(axis=1)) + DEFAULT_EPS_T  # (T,) on the primitive's grid
    assert tr.radius_t.min() >= DEFAULT_EPS_T
    np.testing.assert_allclose(tr.radius_t[0], want[0], rtol=1e-12)
    assert tr.radius_t.max() <= want.max() + 1e-12
    p0, _ = _fk(model, refs.q0, tr.fid)
    assert np.linalg.norm(p0 - traj.mean[0]) < 1e-3
    assert refs.duration_s == pytest.approx(traj.t[-1] - traj.t[0])


def test_a_frame_the_robot_lacks_is_an_input_error_listing_its_frames(
    lwr, moving_primitive
) -> None:
    robot, model = lwr
    prim = dataclasses.replace(moving_primitive, dims=("wing.x", "wing.y", "wing.z"))
    with pytest.raises(InputError, match="has no frame 'wing'; its frames: .*ee"):
        multiframe_references(robot, model, prim, 1e-3)
