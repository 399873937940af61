"""The tube controller on justin19 (passive mimic torso joint): eq. 7 assembled from exact
terms, the stiffness against the independent implementation, the modal damping ratio."""

from __future__ import annotations

import os

import numpy as np
import pytest

ZETA_TOL = 1e-6  # modal damping ratio: exact up to eigen-solver rounding
TORQUE_TOL = 1e-9  # relative: same float operations in a different order
PERTURB_RAD = 0.05  # joint perturbation off q_d, so every potential is off zero
SEED = 3


def _hold_primitive():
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
def setup():
    from kinteach.sim.config import RunConfig
    from kinteach.sim.setup import prepare

    return prepare(RunConfig("justin19", _hold_primitive(), controller="tube", duration=0.5))


def _state(setup, q, qd):
    """Fill the loop's data as the loop does (coupled dynamics on the mimic model)."""
    import pinocchio as pin

    model, data = setup.pin_model, setup.pin_data
    setup.robot.dynamics().compute_all_terms(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    return model, data


def test_damping_gives_the_modal_ratio(setup) -> None:
    """At q = q_d the linearized impedance joints M e'' + D e' + K e = 0 have every mode above
    the floor damped with ratio zeta = 0.7, and the modes below it with 2 zeta omega_floor;
    the neck (head joints) is under joint PD, outside the impedance."""
    from scipy.linalg import eigh

    c = setup.controller
    q = c.Pq[0].copy()
    model, data = _state(setup, q, np.zeros(model_nv(setup)))
    c.reset(0.0, q, np.zeros(model.nv))
    c.step(0.0, q, np.zeros(model.nv))
    imp = c.imp_idx
    M = setup.robot.dynamics().mass_matrix(q)[np.ix_(imp, imp)]
    K = c.stiffness_matrix
    D = c.damping_matrix
    lam, Q = eigh(K, M)
    omega = np.sqrt(np.maximum(lam, 0.0))
    d = np.diag(Q.T @ D @ Q)  # modal damping 2 zeta omega_i
    target = 2.0 * c.zeta * np.maximum(omega, c.omega_floor)
    assert np.allclose(d, target, rtol=ZETA_TOL, atol=ZETA_TOL)
    off = Q.T @ D @ Q - np.diag(d)
    assert np.abs(off).max() < ZETA_TOL * np.abs(d).max()
    assert np.sum(omega > c.omega_floor) >= imp.size - 2  # stiff at the reference (k0)
    names = setup.robot.joint_names
    assert {names[int(j)] for j in c.pos_idx} == {"head_joint_1", "head_joint_2"}


def model_nv(setup) -> int:
    return int(setup.pin_model.nv)


def test_step_is_eq7_at_rest(setup) -> None:
    """At q = q_d, qd = qd_d = 0 with the reference at rest the torque is g(q) (s = 0, D e' = 0,
    M qdd_d = C qd_d = 0 up to the smoothing's tiny start acceleration)."""
    c = setup.controller
    q = c.Pq[-1].copy()
    _model, data = _state(setup, q, np.zeros(model_nv(setup)))
    tau = c.step(c.K_end * setup.config.dt, q, np.zeros(model_nv(setup)))
    assert np.allclose(tau, data.g, atol=1e-6)


def test_step_equals_eq7_from_independent_terms(setup) -> None:
    """Off the reference and moving, the torque equals eq. 7 assembled from independent parts:
    g and M from ``Robot.dynamics()``, the Coriolis *matrix* ``dynamics().coriolis(q, qd)``
    times qd_d (the controller uses nle polarization), ``s`` and ``K`` from
    ``kinteach.control.stiffness.tube_terms`` on the controller's frame errors, and the
    controller's own D; the neck's joint PD."""
    from kinteach.control.stiffness import tube_terms
    from kinteach.control.tube_controller import STILL_QD

    c = setup.controller
    dyn = setup.robot.dynamics()
    rng = np.random.default_rng(SEED)
    k = c.K_end // 2
    t = k * setup.config.dt
    q_d, qd_d, qdd_d = c.Pq[k], c.Vq[k] + 0.2 * rng.standard_normal(c.nv), c.Aq[k]
    Vq = c.Vq
    c.Vq = Vq.copy()  # a moving reference at this sample (the fixture's is at rest)
    c.Vq[k] = qd_d
    c._moving_v[k] = True  # the rest table was built from the original (still) reference
    q = q_d + PERTURB_RAD * rng.standard_normal(c.nv)
    qd = rng.standard_normal(c.nv)
    _state(setup, q, qd)
    c.reset(0.0, q, qd)
    try:
        tau = c.step(t, q, qd)  # first step: D is recomputed here
    finally:
        c.Vq = Vq
        c._moving_v[k] = bool(np.abs(Vq[k]).max() > STILL_QD)
    s_ref, K_ref = tube_terms(c.frame_errors(k))
    imp, pos = c.imp_idx, c.pos_idx
    assert np.allclose(c.stiffness_matrix, K_ref[np.ix_(imp, imp)], rtol=0,
                       atol=TORQUE_TOL * np.abs(K_ref).max())  # fmt: skip
    e_dot = qd - qd_d
    ref = dyn.gravity(q) + dyn.mass_matrix(q) @ qdd_d + dyn.coriolis(q, qd) @ qd_d
    ref[imp] -= c.damping_matrix @ e_dot[imp] + s_ref[imp]
    ref[pos] += c.Kp * (q_d[pos] - q[pos]) - c.Kd * e_dot[pos]
    assert np.abs(s_ref[pos]).max() == 0.0  # the neck moves no tube frame
    assert np.allclose(tau, ref, rtol=0, atol=TORQUE_TOL * np.abs(ref).max())


@pytest.mark.parametrize("moving", ["v_and_a", "a_only"])
def test_step_with_a_moving_acceleration_equals_eq7(setup, moving: str) -> None:
    """With qdd_d (and qd_d) nonzero the torque still equals eq. 7 from independent terms:
    ``M qdd_d + C qd_d`` by the controller's rnea polarization (both moving) or its matrix
    product (qd_d at rest) against ``dynamics().mass_matrix`` and ``coriolis``; a few steps
    in a row (the views of data.oMf and the preallocated arrays follow each new state)."""
    from kinteach.control.stiffness import tube_terms

    c = setup.controller
    dyn = setup.robot.dynamics()
    rng = np.random.default_rng(SEED + 1)
    k = c.K_end // 3
    t = k * setup.config.dt
    tables = c.Vq, c.Aq, list(c._moving_v), list(c._moving_a)
    c.Vq, c.Aq = c.Vq.copy(), c.Aq.copy()
    c.Vq[k] = 0.0 if moving == "a_only" else 0.2 * rng.standard_normal(c.nv)
    c.Aq[k] = 2.0 * rng.standard_normal(c.nv)
    c._moving_v[k], c._moving_a[k] = moving != "a_only", True
    try:
        c.reset(0.0, c.Pq[k], np.zeros(c.nv))
        for i in range(3):
            q = c.Pq[k] + PERTURB_RAD * rng.standard_normal(c.nv)
            qd = rng.standard_normal(c.nv)
            _state(setup, q, qd)
            tau = c.step(t, q, qd)  # D recomputed at the first step only (damping_every)
            qd_d, qdd_d = c.Vq[k], c.Aq[k]
            s_ref, _K = tube_terms(c.frame_errors(k))
            imp, pos = c.imp_idx, c.pos_idx
            e_dot = qd - qd_d
            ref = dyn.gravity(q) + dyn.mass_matrix(q) @ qdd_d + dyn.coriolis(q, qd) @ qd_d
            ref[imp] -= c.damping_matrix @ e_dot[imp] + s_ref[imp]
            ref[pos] += c.Kp * (c.Pq[k][pos] - q[pos]) - c.Kd * e_dot[pos]
            assert np.allclose(tau, ref, rtol=0, atol=TORQUE_TOL * np.abs(ref).max()), i
    finally:
        c.Vq, c.Aq = tables[0], tables[1]
        c._moving_v[:], c._moving_a[:] = tables[2], tables[3]


def test_hessian_blocks_equal_the_frame_wrench_hessians(setup) -> None:
    """The controller's stacked Cartesian Hessian (written with one indexed assignment) is the
    block diagonal of ``stiffness._frame_wrench``'s (6, 6) Hessians of the same frame errors,
    with zero blocks for the components a frame lacks."""
    from scipy.linalg import block_diag

    from kinteach.control.stiffness import _frame_wrench

    c = setup.controller
    rng = np.random.default_rng(SEED + 2)
    k = c.K_end // 2
    q = c.Pq[k] + PERTURB_RAD * rng.standard_normal(c.nv)
    _state(setup, q, np.zeros(c.nv))
    c._errors(k)
    H = c._hessian()
    ref = block_diag(*[_frame_wrench(fe)[1] for fe in c.frame_errors(k)])
    assert np.allclose(H, ref, rtol=0, atol=TORQUE_TOL * np.abs(ref).max())


def _forms(c, setup):
    """The numpy form (chosen with ``kinteach.native.numpy_only()``) and the form the run
    binds by default, each writing its own J (6m, nv) and w (6m,)."""
    from kinteach import native
    from kinteach.control.tube_wrench import bind_frame_errors

    m6 = 6 * len(c.frames)
    arrays = [(np.zeros((m6, c.nv)), np.zeros(m6)) for _ in range(2)]
    model, data = setup.pin_model, setup.pin_data
    with native.numpy_only():
        ref = bind_frame_errors(c.frames, model, data, *arrays[0])
    return (ref, *arrays[0]), (bind_frame_errors(c.frames, model, data, *arrays[1]), *arrays[1])


def test_frame_errors_without_placement_views_are_the_same(setup) -> None:
    """The numpy form that reads ``data.oMf`` per step (for bindings whose SE3 members are not
    views) gives the same stacked Jacobian, wrench and deviations as with the cached views."""
    from dataclasses import replace

    from kinteach.control.tube_wrench import NumpyFrameErrors

    c = setup.controller
    rng = np.random.default_rng(SEED + 3)
    k = c.K_end // 2
    _state(setup, c.Pq[k] + PERTURB_RAD * rng.standard_normal(c.nv), np.zeros(c.nv))
    (views, J, w), _default = _forms(c, setup)
    views.errors(k)
    bare = [replace(fr, t_view=None, R_view=None) for fr in c.frames]
    J2, w2 = np.zeros_like(J), np.zeros_like(w)
    copies = NumpyFrameErrors(bare, setup.pin_model, setup.pin_data, J2, w2)
    copies.errors(k)
    assert np.array_equal(J2, J) and np.array_equal(w2, w) and np.abs(w).max() > 0.0
    assert copies.deviations() == views.deviations()
    assert all(fr.t_view is not None for fr in c.frames)  # this stack's bindings give views


KERNEL_TOL = 1e-12  # relative: the C kernel runs the same scalar formulas (libm's tanh, atan2)


@pytest.mark.parametrize("spread", [PERTURB_RAD, 1.5])
def test_tube_errors_kernel_equals_the_python_formulas(setup, spread: float) -> None:
    """kinteach.native.tube_errors gives the numpy form's stacked wrench, deviations, radii
    and axes (small deviations and, at 1.5 rad joint spread, large rotations past pi/2 that take
    the general angle-axis formula), and so the same torque (the controller reset inside and
    outside ``numpy_only()``)."""
    from kinteach import native
    from kinteach.control.tube_wrench import NativeFrameErrors, NumpyFrameErrors

    c = setup.controller
    # switched off (KINTEACH_NATIVE=0, CI's numpy pass), or not built outside CI (CI builds them)
    off = os.environ.get("KINTEACH_NATIVE", "1") == "0"
    if native.kernels() is None and (off or not os.environ.get("CI")):
        pytest.skip("C kernels switched off or not built")
    (ref, J_n, w_n), (kern, J_c, w_c) = _forms(c, setup)
    assert isinstance(ref, NumpyFrameErrors) and isinstance(kern, NativeFrameErrors)
    rng = np.random.default_rng(SEED + 4)
    large = 0
    for _ in range(20):
        k = int(rng.integers(0, c.K_end + 1))
        q = c.Pq[k] + spread * rng.standard_normal(c.nv)
        qd = rng.standard_normal(c.nv)
        _state(setup, q, qd)
        ref.errors(k)
        kern.errors(k)
        devs = np.array(kern.deviations())
        devs_n = np.array(ref.deviations())
        large += int((devs_n[:, 5] > np.pi / 2).any())
        taus = []
        for numpy_form in (True, False):
            if numpy_form:
                with native.numpy_only():
                    c.reset(0.0, q, qd)
            else:
                c.reset(0.0, q, qd)
            taus.append(c.step(k * setup.config.dt, q, qd))
        np.testing.assert_array_equal(J_c, J_n)
        for a, b in ((w_c, w_n), (devs, devs_n), (taus[1], taus[0])):
            np.testing.assert_allclose(a, b, rtol=KERNEL_TOL, atol=KERNEL_TOL * 1e-3)
    c.reset(0.0, c.Pq[0], np.zeros(c.nv))
    assert (large > 0) == (spread > 1.0)  # the general formula ran at the large spread
