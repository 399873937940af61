"""The C kernels (kinteach.native) against their numpy reference laws, on random inputs."""

from __future__ import annotations

import os

import numpy as np
import pytest

from kinteach import native
from kinteach.control.impedance import NULL_LAMBDA, CartesianImpedanceController
from kinteach.control.interface import ControllerContext
from kinteach.control.reference import CartesianReference

K = native.kernels()
needs_kernels = pytest.mark.skipif(
    K is None and not os.environ.get("CI"), reason="C kernels not built (KINTEACH_NATIVE=0?)"
)
LOG3_TOL = 1e-10  # rad; measured 9e-12 at pi - 1e-6 (where log is ill-conditioned), 1e-16 below
LAW_REL_TOL = 1e-12  # relative to the torque's size; the C and numpy sums differ in order only


def test_kernels_are_built_in_ci() -> None:
    """CI installs the package with a C compiler: the kernels must be there (a failed build
    would silently slow every run by ~10 us a step)."""
    if os.environ.get("CI") and os.environ.get("KINTEACH_NATIVE", "1") != "0":
        assert native.status() == "native"
    else:
        assert native.status() in ("native", "off", "stale", "missing")
    assert (native.status() == "native") == (K is not None)


@needs_kernels
@pytest.mark.parametrize(
    "theta", [0.0, 1e-9, 1e-5, 2e-4, 1e-2, 0.7, 2.0, 3.0, np.pi - 2e-3, np.pi - 1e-4, np.pi - 1e-6]
)
def test_log3_matches_pinocchio(theta: float) -> None:
    """log3 of exp3(theta a) is theta a (Pinocchio's log3 as the reference), for random axes,
    in both memory orders, across the small-angle and near-pi branches."""
    import pinocchio as pin

    rng = np.random.default_rng(int(theta * 1e6) % 2**31)
    for _ in range(50):
        a = rng.standard_normal(3)
        a /= np.linalg.norm(a)
        R = pin.exp3(theta * a)
        for Rm in (np.ascontiguousarray(R), np.asfortranarray(R)):
            out = np.empty(3)
            K.log3(Rm, out)
            np.testing.assert_allclose(out, pin.log3(R), rtol=0, atol=LOG3_TOL)


def _impedance_numpy(J, q, qd, p, R, p_d, v_d, R_d, q_rest, g, S, D, K_r, D_r, K_n, D_n, lam2,
                     lower=False):  # fmt: skip
    """kinteach.control.impedance's law written out term by term (the module docstring); with
    ``lower`` the rotation acts through the position task's null-space projector N_p^T."""
    import pinocchio as pin

    xd = J @ qd
    F = S * (p_d - p) + D * (v_d - xd[:3])
    m = K_r * pin.log3(R_d @ R.T) - D_r * xd[3:]
    tau0 = K_n * (q_rest - q) - D_n * qd
    NT = np.eye(q.size) - J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), J)
    Jv = J[:3]
    NpT = np.eye(q.size) - Jv.T @ np.linalg.solve(Jv @ Jv.T + lam2 * np.eye(3), Jv)
    rot = (NpT if lower else np.eye(q.size)) @ (J[3:].T @ m)
    return g + Jv.T @ F + rot + NT @ tau0


@needs_kernels
@pytest.mark.parametrize("lower", [False, True])
@pytest.mark.parametrize("nv", [5, 6, 7, 19])
def test_impedance_kernel_matches_the_law(nv: int, lower: bool) -> None:
    """impedance_tau equals the impedance law term by term on random states, Jacobians (any
    memory order) and gains, with the orientation in one 6-D task or below the position
    (``lower``); e_p is p_d - p."""
    import pinocchio as pin

    rng = np.random.default_rng(nv)
    for i in range(40):
        J = rng.standard_normal((6, nv)) * (1e-3 if i % 10 == 0 else 1.0)  # some near-singular
        if i % 2:
            J = np.asfortranarray(J)
        q, qd, q_rest, g = (rng.standard_normal(nv) for _ in range(4))
        p, p_d, v_d = (rng.standard_normal(3) for _ in range(3))
        R = np.asfortranarray(pin.exp3(rng.standard_normal(3)))
        R_d = pin.exp3(rng.standard_normal(3) * 0.3) @ R
        gains = tuple(float(x) for x in rng.uniform(0.1, 300.0, 6))
        lam2 = NULL_LAMBDA**2
        tau, e_p = np.empty(nv), np.empty(3)
        info = K.impedance_tau(J, q, qd, p, R, p_d, v_d, R_d, q_rest, g, *gains, lam2, tau, e_p,
                               lower)  # fmt: skip
        ref = _impedance_numpy(J, q, qd, p, R, p_d, v_d, R_d, q_rest, g, *gains, lam2, lower)
        assert info == 0
        np.testing.assert_allclose(tau, ref, rtol=0, atol=LAW_REL_TOL * np.abs(ref).max() * 10)
        np.testing.assert_array_equal(e_p, p_d - p)


@needs_kernels
def test_impedance_kernel_reports_a_non_finite_jacobian() -> None:
    """A NaN in J makes J J^T + lambda^2 I fail the Cholesky: info 1 and a NaN torque, as the
    numpy law's dposv failure branch."""
    nv = 7
    J = np.ones((6, nv))
    J[2, 3] = np.nan
    z = np.zeros(nv)
    tau, e_p = np.empty(nv), np.empty(3)
    info = K.impedance_tau(
        J, z, z, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), np.eye(3), z, z,
        1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-6, tau, e_p,
    )  # fmt: skip
    assert info == 1 and np.isnan(tau).all()


@needs_kernels
def test_impedance_kernel_refuses_wrong_shapes() -> None:
    """A wrongly shaped argument raises ValueError naming it (no memory read past an array)."""
    nv = 7
    z = np.zeros(nv)
    v3, m3 = np.zeros(3), np.eye(3)
    gains = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-6]
    args = [np.zeros((6, nv)), z, z, v3, m3, v3, v3, m3, z, z, *gains, np.empty(nv), np.empty(3)]
    bad = list(args)
    bad[0] = np.zeros((6, nv + 1))
    with pytest.raises(ValueError, match="J: shape"):
        K.impedance_tau(*bad)
    bad = list(args)
    bad[9] = np.zeros(nv - 1)
    with pytest.raises(ValueError, match="g: length"):
        K.impedance_tau(*bad)
    bad = list(args)
    bad[17] = np.zeros(nv).astype(np.float32)
    with pytest.raises(ValueError, match="tau"):
        K.impedance_tau(*bad)


@needs_kernels
@pytest.mark.parametrize("orientation", ["lower", "pose"])
def test_impedance_controller_same_torque_with_and_without_kernels(sim, orientation) -> None:
    """The controller's C path and its numpy path give the same torque on random lwr4 states
    (Pinocchio's real Jacobians, gravity and frame views), in both orientation modes."""
    import pinocchio as pin

    robot, model, data, _mj, _md = sim
    fid = robot.frame_id(model, "ee")
    d0 = model.createData()
    pin.framesForwardKinematics(model, d0, robot.home)
    p0 = d0.oMf[fid].translation.copy()
    ref = CartesianReference(np.array([0.0, 1.0]), np.stack([p0, p0 + 0.05]))
    ctx = ControllerContext(model, data, robot, 1e-3)
    ctrl = CartesianImpedanceController(ctx, "ee", fid, ref, orientation=orientation)
    ctrl.reset(0.0, robot.home, np.zeros(model.nv))
    with native.numpy_only():
        ref_ctrl = CartesianImpedanceController(ctx, "ee", fid, ref, orientation=orientation)
        ref_ctrl.reset(0.0, robot.home, np.zeros(model.nv))
    assert ctrl.uses_kernel and not ref_ctrl.uses_kernel
    rng = np.random.default_rng(7)
    for i in range(30):
        q = robot.home + rng.normal(0.0, 0.3, model.nv)
        qd = rng.normal(0.0, 0.5, model.nv)
        pin.computeAllTerms(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        t = i / 30
        tau_c = ctrl.step(t, q, qd)
        tau_n = ref_ctrl.step(t, q, qd)
        np.testing.assert_allclose(
            tau_c, tau_n, rtol=0, atol=LAW_REL_TOL * np.abs(tau_n).max() * 10
        )


@needs_kernels
@pytest.mark.parametrize("damped", [False, True])
def test_observer_kernel_matches_the_momentum_observer(damped: bool) -> None:
    """observer_step run over a random sequence of states gives MomentumObserver's estimate at
    every step (M read from its upper triangle: the lower one holds garbage, as Pinocchio's crba
    may leave it; with and without joint damping D)."""
    from kinteach.estimation.observer import MomentumObserver

    class _Data:
        pass

    for nv in (7, 19):
        rng = np.random.default_rng(nv + damped)
        model = type("M", (), {"nv": nv})()
        D = rng.uniform(0.1, 2.0, nv) if damped else None
        with native.numpy_only():  # the numpy step, as the reference
            obs = MomentumObserver(model, 1e-3, 100.0, damping=D)
        assert not obs.uses_kernel
        Mp, qp, r, c = np.zeros((nv, nv)), np.zeros(nv), np.zeros(nv), np.zeros(nv)
        for k in range(20):
            A = rng.standard_normal((nv, nv))
            M = A @ A.T + nv * np.eye(nv)
            data = _Data()
            data.M = np.triu(M) + np.tril(rng.standard_normal((nv, nv)), -1) * 1e3
            data.nle = rng.standard_normal(nv)
            data.g = np.zeros(nv)  # read with M and nle (a new _Data each step: new views)
            qd, tau = rng.standard_normal(nv), rng.standard_normal(nv)
            ref = obs.step(qd * 0.0, qd, tau, data).copy()
            K.observer_step(
                data.M, data.nle, qd, tau, D, Mp, qp, r, c,
                obs.gain, 1.0 - obs.gain * obs.dt, obs.gain * obs.dt, k > 0,
            )  # fmt: skip
            np.testing.assert_allclose(r, ref, rtol=1e-12, atol=1e-9)


PRIO_REL_TOL = 1e-11  # relative to max(1, |qdot|): measured 7e-13 over 3000 random stacks with
# near-dependent rows (conditioning amplifies the SVDs' last-bit differences)


def _stack(rng: np.random.Generator, nv: int, kind: int) -> list:
    from kinteach.control.prioritized import TaskTerm

    terms = []
    for k in range(int(rng.integers(1, 4))):
        m = int(rng.choice([1, 3, 6]))
        J = rng.standard_normal((m, nv))
        if kind == 1:
            J[-1] = J[0] * 0.999  # nearly dependent rows: damped directions
        elif kind == 2:
            J *= 0.01  # every direction damped (sigma < eps)
        elif kind == 3 and k > 0:
            J[0] = terms[0].J[0]  # a direction a higher task already took (rank drop)
        elif kind == 4:
            J[:, 2] = 0.0  # a joint no task moves
        elif kind == 5 and m > 1:  # a contact point near the base: two joints move it, and
            J[:, 2:] = 0.0  # with 3 rows one singular value is exactly 0 (rounding noise in
            J *= 0.01  # the SVD, which must not be chased: it kept 60 sweeps from converging)
            J[-1] = -(J[0] + J[1]) if m == 3 else J[-1]
        terms.append(TaskTerm(J, rng.standard_normal(m)))
    return terms


@needs_kernels
@pytest.mark.parametrize("kind", range(6))
@pytest.mark.parametrize("nv", [7, 19])
def test_prioritized_solve_matches_the_recursion(nv: int, kind: int) -> None:
    """prioritized_solve equals prioritized_velocity (the damped-SVD recursion with its
    one-row and Cholesky paths) on random stacks: well-conditioned, near-singular, all damped,
    rank-deficient against a higher task, with a joint no task uses, exactly rank-deficient
    (a zero singular value)."""
    from kinteach.control.prioritized import (
        DEFAULT_DAMPING,
        DEFAULT_RANK_TOL,
        prioritized_velocity,
    )

    rng = np.random.default_rng(100 * nv + kind)
    for _ in range(60):
        terms = _stack(rng, nv, kind)
        ref = prioritized_velocity(terms, nv)
        out = np.empty(nv)
        K.prioritized_solve(
            tuple((t.J, t.xdot) for t in terms), DEFAULT_DAMPING, DEFAULT_RANK_TOL, out
        )
        scale = max(1.0, float(np.abs(ref).max()))
        np.testing.assert_allclose(out, ref, rtol=0, atol=PRIO_REL_TOL * scale)


@needs_kernels
def test_prioritized_solve_keeps_the_higher_task() -> None:
    """Theorem-level property: a lower task never changes the velocity of a full-rank higher
    task (J_1 qdot = xdot_1 exactly, with or without the lower task)."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        J1, x1 = rng.standard_normal((3, 7)), rng.standard_normal(3)
        J2, x2 = rng.standard_normal((6, 7)), rng.standard_normal(6)
        out = np.empty(7)
        K.prioritized_solve(((J1, x1), (J2, x2)), 0.02, 1e-9, out)
        np.testing.assert_allclose(J1 @ out, x1, rtol=0, atol=1e-10)


@needs_kernels
def test_pack_floats_writes_the_wire_float_record() -> None:
    """pack_floats appends exactly wire.float_record's bytes (header, then float64s) for
    numbers, lists, tuples and float64 arrays, after a buffer of any length (unaligned); a part
    that is not a number raises TypeError and leaves the buffer as it was."""
    from kinteach.record import wire

    rng = np.random.default_rng(9)
    for lead in (b"", b"x", b"abcdefg"):
        buf = bytearray(lead)
        a, v = rng.standard_normal(7), rng.standard_normal((2, 3))
        parts = (0.25, [1, 2.5, True], (3.0,), a, np.ascontiguousarray(v), np.float64(-1.0))
        n = K.pack_floats(buf, 42, parts)
        vals = [0.25, 1.0, 2.5, 1.0, 3.0, *a.tolist(), *v.ravel().tolist(), -1.0]
        assert n == len(vals)
        assert bytes(buf) == lead + wire.float_record(n).pack(42, 8 * n, *vals)
        before = bytes(buf)
        with pytest.raises(TypeError):
            K.pack_floats(buf, 42, (1.0, [2.0, "x"]))
        with pytest.raises(TypeError):
            K.pack_floats(buf, 42, (np.arange(3),))  # int64: not float64
        assert bytes(buf) == before


@needs_kernels
def test_small_ttc_kernels_match_numpy() -> None:
    """log3_of_product = pin.log3(A @ B.T); push_row = ttc_controller.push_row ([n; r x n]^T J);
    symv_add = y + alpha M (x - x_prev) from M's upper triangle."""
    import pinocchio as pin

    from kinteach.control.ttc_controller import push_row

    rng = np.random.default_rng(21)
    for _ in range(50):
        A, B = pin.exp3(rng.standard_normal(3)), np.asfortranarray(pin.exp3(rng.standard_normal(3)))
        out = np.empty(3)
        K.log3_of_product(A, B, out)
        np.testing.assert_allclose(out, pin.log3(A @ B.T), rtol=0, atol=LOG3_TOL)
        J = rng.standard_normal((6, 7))
        r, n = tuple(rng.standard_normal(3).tolist()), tuple(rng.standard_normal(3).tolist())
        row = np.empty((1, 7))
        K.push_row(J, *r, *n, row)
        np.testing.assert_allclose(row, push_row(J, r, n), rtol=1e-12, atol=1e-12)
        S = rng.standard_normal((7, 7))
        M = S @ S.T
        M_up = np.triu(M) + np.tril(rng.standard_normal((7, 7)), -1)
        y, x, xp = (rng.standard_normal(7) for _ in range(3))
        ref = y + 1e3 * M @ (x - xp)
        K.symv_add(y, 1e3, M_up, x, xp)
        np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-9)


@needs_kernels
def test_kernels_take_numpy_arrays_and_buffers_alike() -> None:
    """Arrays reach the kernels through numpy's C API (strides, dtype, byte order and
    writability read from the array), anything else through the buffer protocol: the same
    results for a strided view, a copy and a memoryview, and the same refusals."""
    assert K is not None  # needs_kernels
    rng = np.random.default_rng(5)
    q = rng.uniform(-1.0, 1.0, 14)[::2]  # a strided view (7,)
    lo, hi, vlim = -np.ones(7), np.ones(7), np.full(7, 2.0)
    assert K.state_ok(q, q, lo, hi, vlim) is True
    assert K.state_ok(q.copy(), memoryview(q.copy()), lo, hi, vlim) is True
    assert K.state_ok(q + 5.0, q, lo, hi, vlim) is False
    raw, limit = rng.uniform(-3.0, 3.0, 7), np.ones(7)
    out_np, out_mv = np.empty(7), np.empty(7)
    K.clamp_into(raw, limit, out_np, None)
    K.clamp_into(memoryview(raw), memoryview(limit), memoryview(out_mv), None)
    np.testing.assert_array_equal(out_np, np.clip(raw, -1.0, 1.0))
    np.testing.assert_array_equal(out_mv, out_np)
    frozen = np.empty(7)
    frozen.flags.writeable = False
    with pytest.raises(TypeError, match="writable"):
        K.clamp_into(raw, limit, frozen, None)
    with pytest.raises(ValueError, match="float64"):
        K.state_ok(q.astype(">f8"), q, lo, hi, vlim)  # the other byte order
    with pytest.raises(ValueError, match="float64"):
        K.state_ok(q.astype(np.float32), q, lo, hi, vlim)
    with pytest.raises(ValueError, match="dimension"):
        K.state_ok(q.reshape(7, 1), q, lo, hi, vlim)
    with pytest.raises(ValueError, match="length"):
        K.state_ok(q, q[:6], lo, hi, vlim)
