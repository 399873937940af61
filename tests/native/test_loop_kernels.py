"""The loop's glue kernels (forces, torque limits, tracking error, divergence test) against the
Python they replace, and a whole run with and without the kernels."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from native_recipes import push_run

from kinteach import native
from kinteach.sim.forces import ForceApplier
from kinteach.sim.monitor import DivergenceMonitor
from kinteach.sim.stats import TrackingError

K = native.kernels()
pytestmark = pytest.mark.skipif(
    K is None and not os.environ.get("CI"), reason="C kernels not built (KINTEACH_NATIVE=0?)"
)
WRENCH_TOL = 1e-12  # N, Nm: the same scalar formulas, so equal to rounding
RUN_TOL = 1e-9  # m: the C and numpy laws differ in the last bits, a 0.3 s run stays that close


class _F:
    def __init__(self, frame: str, offset, force) -> None:
        self.frame = frame
        self.point_offset = np.asarray(offset, float)
        self.force = np.asarray(force, float)


def _applier(mj, frames):
    return ForceApplier(
        {f: mj.link_body[link] for f, link in frames.items()},
        {f: mj.link_site[link] for f, link in frames.items()},
    )


class _Pair:
    """Two MjData and two ForceAppliers on them: the kernel's and the Python one."""

    def __init__(self, mj, frames) -> None:
        import mujoco

        self.mj = mj
        self.d = (mujoco.MjData(mj.model), mujoco.MjData(mj.model))
        with native.numpy_only():
            python = _applier(mj, frames)
        self.a = (_applier(mj, frames), python)
        assert self.a[0].uses_kernel and not python.uses_kernel

    def write_at(self, robot, rng: np.random.Generator, forces) -> None:
        """Both appliers write ``forces`` at the same random state; they must agree."""
        import mujoco

        q = np.clip(robot.home + 0.4 * rng.standard_normal(robot.nq), robot.q_min, robot.q_max)
        for d, a in zip(self.d, self.a, strict=True):
            self.mj.set_state(d, q, np.zeros(robot.nq))
            mujoco.mj_forward(self.mj.model, d)
            a.write(d, forces)
        np.testing.assert_allclose(self.d[0].xfrc_applied, self.d[1].xfrc_applied, rtol=0,
                                   atol=WRENCH_TOL)  # fmt: skip
        for x, y in zip(self.a[0].applied(), self.a[1].applied(), strict=True):
            assert x.frame == y.frame and x.force == y.force
            np.testing.assert_allclose(x.point, y.point, rtol=0, atol=WRENCH_TOL)
        assert self.a[0].norms() == pytest.approx(self.a[1].norms(), abs=WRENCH_TOL)


def test_apply_forces_matches_the_scalar_python(sim) -> None:
    """Random point forces (offsets, two on one link, frames coming and going between calls):
    the kernel writes the same xfrc_applied and reports the same applied points as
    ForceApplier's Python path."""
    robot, _model, _data, mj, _md = sim
    frames = {"ee": robot.link("ee"), "elbow": robot.link("elbow"), "wrist": robot.link("wrist")}
    pair = _Pair(mj, frames)
    rng = np.random.default_rng(5)
    for step in range(40):
        names = rng.choice(sorted(frames), size=int(rng.integers(0, 4)), replace=True)
        forces = [_F(n, rng.normal(0, 0.05, 3) * (step % 2), rng.normal(0, 20, 3)) for n in names]
        pair.write_at(robot, rng, forces)


def test_clamp_into_clips_like_numpy() -> None:
    """clamp_into = np.clip(raw, -limit, limit) into both outputs, NaN kept."""
    rng = np.random.default_rng(2)
    raw = rng.normal(0, 100, 19)
    raw[3] = np.nan
    limit = rng.uniform(1, 80, 19)
    tau, ctrl = np.empty(19), np.zeros(25)[4:23]
    K.clamp_into(raw, limit, tau, ctrl)
    ref = np.minimum(np.maximum(raw, -limit), limit)
    np.testing.assert_array_equal(tau, ref)
    np.testing.assert_array_equal(ctrl, ref)
    K.clamp_into(raw, limit, tau, None)
    np.testing.assert_array_equal(tau, ref)


def test_track_error_accumulates_as_tracking_error() -> None:
    """track_error's sums equal TrackingError.add's bit for bit, the reference held after its
    last row."""
    rng = np.random.default_rng(4)
    P = rng.normal(0, 0.3, (20, 3))
    acc = np.zeros(6)
    ref = TrackingError()
    for k in range(30):
        p = rng.normal(0, 0.3, 3)
        K.track_error(P, k, p, acc)
        r = P[min(k, 19)]
        ref.add(*p.tolist(), *r.tolist())
    got = TrackingError()
    got.set_sums(*acc.tolist())
    assert got.as_dict() == ref.as_dict()
    assert (got.n, got.sum_sq, got.max, got.final) == (ref.n, ref.sum_sq, ref.max, ref.final)


def test_state_ok_agrees_with_the_monitor() -> None:
    """state_ok is True exactly when DivergenceMonitor.check finds nothing (NaN, runaway
    velocity, limit blow-through, infinite velocity limits)."""
    rng = np.random.default_rng(6)
    lo, hi = -np.ones(7), np.ones(7)
    vmax = np.array([1.0, 2.0, np.inf, 1.0, 0.0, 3.0, 1.0])
    mon = DivergenceMonitor(tuple(f"j{i}" for i in range(7)), lo, hi, vmax)
    for _ in range(500):
        q = rng.uniform(-1.2, 1.2, 7)
        qd = rng.normal(0, 3.0, 7)
        if rng.random() < 0.1:
            q[rng.integers(7)] = np.nan
        ok = K.state_ok(q, qd, mon.lo, mon.hi, mon.vlim)
        assert ok == (mon.check(0.0, q, qd) is None)


@pytest.mark.slow
def test_a_run_gives_the_same_numbers_with_and_without_kernels(tmp_path: Path) -> None:
    """A 0.5 s lwr4 impedance run under a 20 N push: the summary's tracking errors and the
    taught motion agree to 1e-9 m with the C kernels and with the numpy laws."""
    from kinteach.sim import simulate

    cfg = push_run(tmp_path, "impedance", duration=0.5, start=0.1, cutoff_hz=5.0)
    results = {"native": simulate(cfg)}
    with native.numpy_only():
        results["python"] = simulate(cfg)
    a, b = results["native"], results["python"]
    for name, e in a.summary["frames"].items():
        f = b.summary["frames"][name]
        assert e["error_max_m"] == pytest.approx(f["error_max_m"], abs=RUN_TOL)
        assert e["error_rms_m"] == pytest.approx(f["error_rms_m"], abs=RUN_TOL)
    np.testing.assert_allclose(a.taught["positions"], b.taught["positions"], atol=RUN_TOL)
    assert a.taught["interaction"] == b.taught["interaction"]


def test_apply_forces_held_forces_follow_the_state(sim) -> None:
    """The Teacher's held forces (the same read-only objects every step) are not re-read, but
    their points and moments follow the new state: equal to the Python path at each step."""
    from kinteach.teach.teacher import AppliedForce, _frozen

    robot, _model, _data, mj, _md = sim
    pair = _Pair(mj, {"ee": robot.link("ee"), "elbow": robot.link("elbow")})
    held = [
        AppliedForce("ee", _frozen((0.0, 0.02, 0.05)), _frozen((3.0, 0.0, -20.0))),
        AppliedForce("elbow", _frozen((0.0, 0.0, 0.0)), _frozen((0.0, 55.0, 0.0))),
    ]
    rng = np.random.default_rng(8)
    for step in range(10):
        pair.write_at(robot, rng, held if step != 6 else held[:1])  # one released for a step


def test_contact_force_matches_the_python_candidate(sim) -> None:
    """contact_force gives contact_point, point_jacobian and force_from_torque's point, J_C,
    force and residual for every link end of the lwr4's chain at random states and torques."""
    import pinocchio as pin

    from kinteach.estimation import contact

    robot, model, data, _mj, _md = sim
    chain = contact.build_chain(model, model.getFrameId(robot.frames["ee"]))
    rng = np.random.default_rng(12)
    for _ in range(30):
        q = robot.home + rng.normal(0.0, 0.5, model.nv)
        pin.computeAllTerms(model, data, q, np.zeros(model.nv))
        tau_e = rng.normal(0.0, 10.0, model.nv)
        for c in range(len(chain.joints)):
            p1, f1, r1, J1 = contact._candidate(model, data, chain, c, tau_e, 5e-3, True)
            with native.numpy_only():
                p2, f2, r2, J2 = contact._candidate(model, data, chain, c, tau_e, 5e-3, True)
            np.testing.assert_allclose(p1, p2, rtol=0, atol=1e-14)
            np.testing.assert_allclose(J1, J2, rtol=0, atol=1e-14)
            np.testing.assert_allclose(f1, f2, rtol=1e-10, atol=1e-10)
            assert r1 == pytest.approx(r2, rel=1e-10, abs=1e-12)


def test_servo_step_matches_the_numpy_servo(sim) -> None:
    """JointVelocityServo's C step gives the numpy step's torque and next reference (clipped
    at the joint limits) over a sequence of commands."""
    from kinteach.control.interface import ControllerContext
    from kinteach.control.position import JointVelocityServo

    robot, model, data, _mj, _md = sim
    ctx = ControllerContext(model, data, robot, 1e-3)
    a = JointVelocityServo(ctx)
    with native.numpy_only():
        b = JointVelocityServo(ctx)
    assert a.uses_kernel and not b.uses_kernel
    rng = np.random.default_rng(13)
    for s in (a, b):
        s.reset(0.0, robot.home, np.zeros(model.nv))
    for k in range(50):
        q, qd = robot.home + rng.normal(0, 0.2, model.nv), rng.normal(0, 1.0, model.nv)
        qdot = rng.normal(0.0, 200.0 if k % 7 == 0 else 1.0, model.nv)  # some past the limits
        for s in (a, b):
            s.command(qdot)
        np.testing.assert_array_equal(a.step(k * 1e-3, q, qd), b.step(k * 1e-3, q, qd))
        np.testing.assert_array_equal(a.q_d, b.q_d)


@pytest.mark.parametrize("order_s", [0, 2, 6])
def test_ttc_weights_match_the_numpy_step(order_s: int) -> None:
    """TaskTransitionController's C step keeps the numpy step's weights (to rounding: the
    (n, n) @ (n, l) product's sum order) over a random switching sequence."""
    from kinteach.control.ttc import TaskTransitionController

    defs = (("T_ee",), ("T_ee", "T_ic"), ("T_ic", "T_ee"))
    a = TaskTransitionController(defs, order_s=order_s, settling_time=0.5, dt=1e-3)
    with native.numpy_only():
        b = TaskTransitionController(defs, order_s=order_s, settling_time=0.5, dt=1e-3)
    assert a.uses_kernel and not b.uses_kernel
    rng = np.random.default_rng(order_s)
    target = 0
    for k in range(3000):
        if k % 400 == 0:
            target = int(rng.integers(0, 3))
        np.testing.assert_allclose(a.step(target), b.step(target), rtol=0, atol=1e-13)
        assert a.active(1e-6) == b.active(1e-6)


@pytest.mark.parametrize("order_s", [1, 3])
def test_ttc_step_active_matches_step_then_active(order_s: int) -> None:
    """``step_active`` (one kernel call, X updated in place) gives the weights and active
    definitions of the numpy ``step`` followed by ``active``, and leaves the same state (a
    plain ``step``/``active`` afterwards agrees too)."""
    from kinteach.control.ttc import TaskTransitionController

    defs = (("T_ee",), ("T_ee", "T_ic"), ("T_ic", "T_ee"))
    a = TaskTransitionController(defs, order_s=order_s, settling_time=0.3, dt=1e-3)
    with native.numpy_only():
        b = TaskTransitionController(defs, order_s=order_s, settling_time=0.3, dt=1e-3)
    assert a.uses_kernel and not b.uses_kernel
    rng = np.random.default_rng(10 + order_s)
    target = 0
    held, copies = [], []
    for k in range(4000):
        if k % 300 == 0:
            target = int(rng.integers(0, 3))
        thr = 1e-6 if k % 2 else 0.0
        w, active = a.step_active(target, thr)
        held.append(w)
        copies.append(w.copy())
        np.testing.assert_allclose(w, b.step(target), rtol=0, atol=1e-13)
        assert list(active) == b.active(thr)
        assert a.active(thr) == b.active(thr)
    assert len({id(w) for w in held}) == len(held), "a returned weight array was reused"
    assert not held[-1].flags.writeable
    np.testing.assert_array_equal(np.array(held), np.array(copies))  # kept arrays unchanged
