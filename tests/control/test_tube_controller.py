"""The tube controller's linearized behaviour on justin19 ([Lee2011] V-B)."""

from __future__ import annotations

import numpy as np
import pytest

ZETA_TOL = 1e-6  # modal damping ratio: exact up to eigen-solver rounding


def _hold_primitive():  # noqa: ANN202
    from kinteach.hmm import learn
    from kinteach.primitive import Primitive
    from kinteach.primitive.frames import frames_demo_from_joints
    from kinteach.robot import load_robot

    robot = load_robot("justin19")
    rng = np.random.default_rng(1)
    seqs = []
    for _ in range(3):
        t = np.arange(0.0, 0.5 + 1e-9, 0.01)
        Q = np.tile(robot.home, (t.size, 1)) + 1e-3 * rng.standard_normal(robot.home.size)
        d = frames_demo_from_joints(robot, t, Q)
        seqs.append((d.t, d.data))
    model, _ = learn(seqs, 2, rng=np.random.default_rng(0))
    return Primitive(model, d.columns, frame="r_hand")


@pytest.fixture(scope="module")
def setup():  # noqa: ANN201
    from kinteach.sim.config import RunConfig
    from kinteach.sim.setup import prepare

    return prepare(RunConfig("justin19", _hold_primitive(), controller="tube", duration=0.5))


def test_damping_gives_the_modal_ratio(setup) -> None:  # noqa: ANN001
    """At q = q_d the linearized impedance joints M e'' + D e' + K e = 0 have every mode above
    the floor damped with ratio zeta = 0.7, and the modes below it with 2 zeta omega_floor."""
    import pinocchio as pin

    from kinteach.control.interface import full_mass_matrix

    c = setup.controller
    model, data = setup.pin_model, setup.pin_data
    q = c.Pq[0].copy()
    pin.computeAllTerms(model, data, q, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    c.reset(0.0, q, np.zeros(model.nv))
    c.step(0.0, q, np.zeros(model.nv))
    imp = c.imp_idx
    M = full_mass_matrix(data.M)[np.ix_(imp, imp)]
    K = c.stiffness_matrix[np.ix_(imp, imp)]
    D = c.damping_matrix
    from scipy.linalg import eigh

    lam, Q = eigh(K, M)
    omega = np.sqrt(np.maximum(lam, 0.0))
    d = np.diag(Q.T @ D @ Q)  # modal damping 2 zeta omega_i
    target = 2.0 * c.zeta * np.maximum(omega, c.omega_floor)
    assert np.allclose(d, target, rtol=ZETA_TOL, atol=ZETA_TOL)
    off = Q.T @ D @ Q - np.diag(d)
    assert np.abs(off).max() < ZETA_TOL * np.abs(d).max()
    assert np.sum(omega > c.omega_floor) >= imp.size - 2  # stiff at the reference (k0)
    assert {model.names[int(j) + 1] for j in c.pos_idx} == {"head_joint_1", "head_joint_2"}


def test_step_is_eq7_at_rest(setup) -> None:  # noqa: ANN001
    """At q = q_d, qd = qd_d = 0 with the reference at rest the torque is g(q) (s = 0, D e' = 0,
    M qdd_d = C qd_d = 0 up to the smoothing's tiny start acceleration)."""
    import pinocchio as pin

    c = setup.controller
    model, data = setup.pin_model, setup.pin_data
    q = c.Pq[-1].copy()
    pin.computeAllTerms(model, data, q, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    tau = c.step(c.K_end * setup.config.dt, q, np.zeros(model.nv))
    assert np.allclose(tau, data.g, atol=1e-6)
