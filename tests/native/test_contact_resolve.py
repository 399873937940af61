"""The native ContactResolver (kinteach/native/_contact_resolve.c) against the Python contact
resolution it replaces in ForceEstimator.step (contact_index over the chains, resolve_contact,
_candidate, _on_axes), on the lwr4: random states and contacts on every link, the hidden
flange contact, the link_5/link_6 tie, no contact, the hint, two chains, bad arguments, and a
whole TTC run with and without the resolver."""

from __future__ import annotations

import gc
import os
from pathlib import Path

import numpy as np
import pytest
from native_recipes import push_run

from kinteach import native
from kinteach.estimation import ForceEstimator, build_chain
from kinteach.estimation import contact as ct
from kinteach.estimation import estimator as est_mod

K = native.kernels()
pytestmark = pytest.mark.skipif(
    K is None and not os.environ.get("CI"), reason="C kernels not built (KINTEACH_NATIVE=0?)"
)
JAC_TOL = 1e-12  # m/rad: the same scalar operations as point_jacobian's numpy (measured 0)
REL_TOL = 1e-12  # point, force, residual relative to their size: rounding of the same formulas
RUN_TOL = 1e-9  # m, N: a 0.4 s TTC run's summary with and without the resolver
THR = 0.1  # Nm, DEFAULT_THRESHOLD
DAMP = ct.FORCE_DAMPING


def _terms(model, data, q, qd=None) -> None:
    import pinocchio as pin

    pin.computeAllTerms(model, data, q, np.zeros(model.nv) if qd is None else qd)
    pin.updateFramePlacements(model, data)


def _chains(robot, model, tips=("ee",)) -> tuple[ct.ContactChain, ...]:
    return tuple(build_chain(model, robot.frame_id(model, t)) for t in tips)


def _reference(model, data, chains, thr, tau_e, hint):
    """ForceEstimator.step's Python path after the observer: ((chain, index), p, f) or None."""
    best, best_i = -1, -1
    for n, chain in enumerate(chains):
        i = ct.contact_index(tau_e, thr, chain)
        if i is not None and i > best_i:
            best, best_i = n, i
    if best < 0:
        return None
    h = hint[1] if hint is not None and hint[0] == best else None
    i, p, f = ct.resolve_contact(model, data, chains[best], best_i, tau_e, DAMP, h)
    return (best, i), p, f


def _native(resolver, tau_e, hint):
    p, f = np.full(3, np.nan), np.full(3, np.nan)
    hc, hi = (-1, -1) if hint is None else hint
    found = resolver.resolve(tau_e, hc, hi, p, f)
    return None if found is None else (found, p, f)


def _assert_same(got, want) -> None:
    if want is None:
        assert got is None
        return
    assert got is not None and got[0] == want[0]
    for x, y in zip(got[1:], want[1:], strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=REL_TOL * max(1.0, np.abs(y).max()))


def _end_jacobian(model, data, chain, c):
    p = ct.contact_point(data, chain, c)
    return p, ct.point_jacobian(model, data, chain.joints[c], p)


def test_resolver_is_exported_and_built_for_the_lwr(sim) -> None:
    """The kernels module has ContactResolver and contact_resolver builds one for the lwr4's
    Data (its J is (6, nv), every chain joint 1-DoF), and ForceEstimator uses it."""
    robot, model, data, _mj, _md = sim
    assert hasattr(K, "ContactResolver")
    assert ct.contact_resolver(model, data, _chains(robot, model), np.full(7, THR)) is not None
    est = ForceEstimator(model, 1e-3, ["flange"])
    _terms(model, data, robot.home)
    est.step(robot.home, np.zeros(7), data.g.copy(), data)
    assert est._resolver is not None and est._rdata is data


def test_justin_keeps_the_python_path() -> None:
    """justin19's Data has 21 Jacobian columns for 19 dofs (mimic joints): no resolver."""
    from kinteach.robot import load_robot
    from kinteach.sim.controllers import chain_tips

    robot = load_robot("justin19")
    model, data = robot.pinocchio()
    assert data.J.shape != (6, model.nv)
    chains = tuple(build_chain(model, f) for f in chain_tips(robot, model))
    assert ct.contact_resolver(model, data, chains, np.full(model.nv, THR)) is None


def test_point_jacobian_and_candidates_match_point_jacobian(sim) -> None:
    """candidate() gives every link end's point and J_C as contact_point + point_jacobian (to
    1e-12), and the force and residual of force_from_torque, at random states and torques."""
    robot, model, data, _mj, _md = sim
    chains = _chains(robot, model)
    res = ct.contact_resolver(model, data, chains, np.full(7, THR))
    rng = np.random.default_rng(40)
    p, f, J_C = np.empty(3), np.empty(3), np.empty((3, 7))
    for _ in range(30):
        _terms(model, data, robot.home + rng.normal(0.0, 0.7, 7))
        tau_e = rng.normal(0.0, 5.0, 7)
        for c in range(7):
            r = res.candidate(tau_e, 0, c, p, f, J_C)
            p_ref, J_ref = _end_jacobian(model, data, chains[0], c)
            np.testing.assert_allclose(p, p_ref, rtol=0, atol=JAC_TOL)
            np.testing.assert_allclose(J_C, J_ref, rtol=0, atol=JAC_TOL)
            f_ref, r_ref = ct.force_from_torque(J_ref, tau_e, DAMP)
            np.testing.assert_allclose(f, f_ref, rtol=0, atol=REL_TOL * np.abs(f_ref).max())
            assert r == pytest.approx(r_ref, rel=1e-10, abs=1e-12)
            assert not J_C[:, chains[0].dofs[c] + 1 :].any()  # distal dofs do not move it


def _contact_torque(model, data, chain, c, rng, noise, normal_to=None):
    """tau_e = J_C^T f for a random ~20 N force at the end of link c (normal to the unit
    vector ``normal_to`` if given), plus relative noise."""
    _, J = _end_jacobian(model, data, chain, c)
    f = rng.normal(0.0, 12.0, 3)
    if normal_to is not None:
        f -= (f @ normal_to) * normal_to
    tau = J.T @ f
    return tau + noise * np.linalg.norm(tau) * rng.standard_normal(tau.size)


@pytest.mark.parametrize("noise", [0.0, 1e-3, 0.03, 0.2])
def test_resolve_matches_the_python_path_on_random_contacts(sim, noise: float) -> None:
    """For forces at every link end at random states (noise 0 to 20 % of |tau_e|: explained,
    barely explained and unexplained), with no hint and with every hint, the resolver picks
    the Python path's (chain, index), point and force."""
    robot, model, data, _mj, _md = sim
    chains = _chains(robot, model)
    thr = np.full(7, THR)
    res = ct.contact_resolver(model, data, chains, thr)
    rng = np.random.default_rng(int(noise * 1e4) + 1)
    seen = set()
    for _ in range(25):
        _terms(model, data, robot.home + rng.normal(0.0, 0.6, 7))
        for c in range(7):
            tau_e = _contact_torque(model, data, chains[0], c, rng, noise)
            for hint in [None, *((0, h) for h in range(8)), (1, 6)]:
                want = _reference(model, data, chains, thr, tau_e, hint)
                _assert_same(_native(res, tau_e, hint), want)
                if want is not None:
                    seen.add(want[0][1])
    if noise <= 0.03:  # (20 % noise loads the last joints: the rule picks link_6 or link_7)
        assert seen >= set(range(1, 7))  # link_1's end lies on the A1 axis: it loads no joint


def test_hidden_flange_contact_and_the_wrist_tie(sim) -> None:
    """A push at the flange (on the A7 axis) is called link_6 by the threshold rule and
    resolved to link_7; a push at the wrist point (link_5's and link_6's coinciding ends, on
    the A5 axis) is called link_4 by the rule and resolved to link_5, the proximal of the tie
    -- by both paths, at random states. The forces are normal to A7 (flange) or A5 (wrist):
    along the axis the rule's own link end lies on the force's line and explains it; where it
    explains tau_e within RESIDUAL_REL anyway, both keep the rule's link."""
    robot, model, data, _mj, _md = sim
    chains = _chains(robot, model)
    thr = np.full(7, THR)
    res = ct.contact_resolver(model, data, chains, thr)
    rng = np.random.default_rng(7)
    hidden = {6: 0, 5: 0, 4: 0}
    for _ in range(40):
        _terms(model, data, robot.home + rng.normal(0.0, 0.5, 7))
        for c, rule, expected, axis in ((6, 5, 6, 6), (5, 3, 4, 4), (4, 3, 4, 4)):
            a = data.oMi[chains[0].joints[axis]].rotation[:, 2]  # (3,) the joint's axis, world
            tau_e = _contact_torque(model, data, chains[0], c, rng, 0.0, a)
            want = _reference(model, data, chains, thr, tau_e, None)
            _assert_same(_native(res, tau_e, None), want)
            if ct.contact_index(tau_e, thr, chains[0]) != rule:
                continue  # a small force's torque on the rule's joint fell below 0.1 Nm
            _, _, r, _ = ct._candidate(model, data, chains[0], rule, tau_e, DAMP, False)
            if r <= ct.RESIDUAL_REL * np.linalg.norm(tau_e):
                expected = rule
            else:
                hidden[c] += 1
            assert want[0] == (0, expected)
    assert min(hidden.values()) >= 20, hidden


def test_no_contact_below_the_thresholds(sim) -> None:
    """|tau_e| at or below every threshold (and NaN) is no contact for both paths; p, f are
    left untouched."""
    robot, model, data, _mj, _md = sim
    chains = _chains(robot, model)
    thr = np.linspace(0.1, 0.4, 7)
    res = ct.contact_resolver(model, data, chains, thr)
    _terms(model, data, robot.home)
    for tau_e in (np.zeros(7), thr.copy(), -thr, np.full(7, np.nan)):
        assert _reference(model, data, chains, thr, tau_e, (0, 3)) is None
        p, f = np.full(3, 7.0), np.full(3, 7.0)
        assert res.resolve(tau_e, 0, 3, p, f) is None
        assert (p == 7.0).all() and (f == 7.0).all()


def test_two_chains_deepest_wins_and_ties_keep_the_first(sim) -> None:
    """With the ee chain and the elbow chain both searched (in either order), a contact beyond
    the elbow goes to the ee chain, one before it to the first chain listed, as in the Python
    loop; the hint counts only on its own chain."""
    robot, model, data, _mj, _md = sim
    thr = np.full(7, THR)
    rng = np.random.default_rng(5)
    elbow = robot.frames.get("elbow")
    assert elbow is not None
    for tips in (("ee", "elbow"), ("elbow", "ee")):
        chains = _chains(robot, model, tips)
        assert len(chains[0].joints) != len(chains[1].joints)
        res = ct.contact_resolver(model, data, chains, thr)
        for _ in range(15):
            _terms(model, data, robot.home + rng.normal(0.0, 0.6, 7))
            ee = tips.index("ee")
            for c in range(7):
                tau_e = _contact_torque(model, data, chains[ee], c, rng, 0.01)
                for hint in (None, (0, 6), (1, 6), (1 - ee, 2)):
                    want = _reference(model, data, chains, thr, tau_e, hint)
                    _assert_same(_native(res, tau_e, hint), want)


def test_estimator_steps_and_hints_match_along_a_push(sim) -> None:
    """Two ForceEstimators on the simulated lwr4 under a 20 N flange push that turns around
    the A7 axis and moves onto link_4: the resolver's and the Python path's estimates (link,
    point, f_e, chain, tau_e) and hints agree at every step."""
    import mujoco

    robot, model, data, mj, md = sim
    Kp, Kd = robot.gains["joint_kp"], robot.gains["joint_kd"]
    fast, ref = ForceEstimator(model, 1e-3, ["flange"]), ForceEstimator(model, 1e-3, ["flange"])
    ref._rdata, ref._resolver = data, None  # this Data takes the Python path
    mj.set_state(md, robot.home, np.zeros(7))
    md.xfrc_applied[:] = 0.0
    links = set()
    for k in range(400):
        q, qd = mj.get_state(md)
        _terms(model, data, q, qd)
        tau = data.g + Kp * (robot.home - q) - Kd * qd
        a, b = fast.step(q, qd, tau, data), ref.step(q, qd, tau, data)
        assert fast._resolver is not None
        assert (a.link, a.chain) == (b.link, b.chain) and fast._hint == ref._hint
        np.testing.assert_array_equal(a.tau_e, b.tau_e)
        np.testing.assert_allclose(a.f_e, b.f_e, rtol=0, atol=REL_TOL * 20.0)
        if a.point is not None:
            np.testing.assert_allclose(a.point, b.point, rtol=0, atol=REL_TOL)
        links.add(a.link)
        link = "flange" if k < 250 else "link_4"
        body = mj.link_body[link]
        fid = model.getFrameId(link)
        point = data.oMf[fid].act(np.array([0.0, 0.0, 0.0] if k < 250 else [0.06, 0.0, 0.1]))
        ang = 0.02 * k
        force = 20.0 * np.array([np.cos(ang), np.sin(ang), 0.3])
        md.xfrc_applied[:] = 0.0
        md.xfrc_applied[body, :3] = force
        md.xfrc_applied[body, 3:] = np.cross(point - md.xipos[body], force)
        mj.set_torque(md, tau)
        mujoco.mj_step(mj.model, md)
    assert {None, "link_7"} <= links and len(links) >= 3


def test_resolver_outlives_the_python_names_of_its_data(sim) -> None:
    """The resolver keeps its Data alive: after the last Python name of the Data is deleted
    (and a collection), resolve still reads valid, unchanged buffers."""
    robot, model, _data, _mj, _md = sim
    chains = _chains(robot, model)
    data = model.createData()
    _terms(model, data, robot.home + 0.2)
    res = ct.contact_resolver(model, data, chains, np.full(7, THR))
    tau_e = _contact_torque(model, data, chains[0], 3, np.random.default_rng(1), 0.0)
    before = _native(res, tau_e, None)
    del data
    gc.collect()
    _assert_same(_native(res, tau_e, None), before)


def test_bad_arguments_raise(sim) -> None:
    """Wrong shapes, types, dofs and argument counts raise TypeError/ValueError, never crash."""
    robot, model, data, _mj, _md = sim
    chain = _chains(robot, model)[0]
    thr = np.full(7, THR)
    spec = ct.contact_resolver(model, data, (chain,), thr)
    origins = tuple(data.oMi[j].translation for j in chain.joints)
    rotations = tuple(data.oMi[j].rotation for j in chain.joints)
    sup = tuple(tuple(range(d + 1)) for d in chain.dofs)
    good = (chain.dofs, chain.offsets, origins, rotations, sup)
    CR = K.ContactResolver
    CR(data.J, (good,), thr, DAMP, 0.05, 1e-3, 1e-6, data)  # the good case builds
    bad = [
        ((np.zeros((5, 7)), (good,), thr), ValueError),
        ((data.J, (good,), np.zeros(6)), ValueError),
        ((data.J, (), thr), ValueError),
        ((data.J, 3, thr), TypeError),
        ((data.J, ((1, 2),), thr), TypeError),
        ((data.J, ((chain.dofs[:3], *good[1:]),), thr), ValueError),
        ((data.J, (((0, 1, 2, 3, 4, 5, 9), *good[1:]),), thr), ValueError),
        ((data.J, ((good[0], np.zeros((7, 2)), *good[2:]),), thr), ValueError),
        ((data.J, ((*good[:2], (np.zeros(4),) * 7, *good[3:]),), thr), ValueError),
        ((data.J, ((*good[:3], ("x",) * 7, good[4]),), thr), TypeError),
        ((data.J, ((*good[:4], ((0, 8),) * 7),), thr), ValueError),
        ((np.zeros((6, 7), dtype=np.float32), (good,), thr), ValueError),
    ]
    for args, exc in bad:
        with pytest.raises(exc):
            CR(*args, DAMP, 0.05, 1e-3, 1e-6)
    with pytest.raises(ValueError, match="damping, residual_rel, axis_tol and tie_rel"):
        CR(data.J, (good,), thr, -1.0, 0.05, 1e-3, 1e-6)
    tau_e, p, f = np.ones(7), np.empty(3), np.empty(3)
    ro = np.empty(3)
    ro.flags.writeable = False
    for args, exc in [
        ((np.ones(6), -1, -1, p, f), ValueError),
        ((tau_e, -1, -1, ro, f), TypeError),
        ((tau_e, -1, -1, p, np.empty(4)), ValueError),
        ((tau_e, "a", -1, p, f), TypeError),
        ((tau_e, -1, -1, p), TypeError),
    ]:
        with pytest.raises(exc):
            spec.resolve(*args)
    for args, exc in [
        ((tau_e, 1, 0, p, f, None), ValueError),
        ((tau_e, 0, 7, p, f, None), ValueError),
        ((tau_e, 0, 0, p, f, np.empty((3, 6))), ValueError),
    ]:
        with pytest.raises(exc):
            spec.candidate(*args)


@pytest.mark.slow
def test_a_ttc_run_is_the_same_with_and_without_the_resolver(tmp_path: Path, monkeypatch) -> None:
    """A 0.4 s lwr4 TTC run (contact resolved every step) under a 20 N push: the summary's
    tracking errors and interaction and the taught motion agree to 1e-9 with the native
    resolver and with the Python resolution (the other kernels on in both)."""
    from kinteach.sim import simulate

    cfg = push_run(tmp_path, "ttc", duration=0.4, start=0.05, cutoff_hz=20.0)
    fast = simulate(cfg)
    used = []
    real = est_mod.contact_resolver
    monkeypatch.setattr(est_mod, "contact_resolver", lambda *a: used.append(real(*a)))
    slow = simulate(cfg)
    assert used and used[0] is not None  # the resolver was eligible, and refused
    for name, e in fast.summary["frames"].items():
        g = slow.summary["frames"][name]
        assert e["error_max_m"] == pytest.approx(g["error_max_m"], abs=RUN_TOL)
        assert e["error_rms_m"] == pytest.approx(g["error_rms_m"], abs=RUN_TOL)
    assert len(fast.summary["interaction"]) == len(slow.summary["interaction"]) >= 1
    for x, y in zip(fast.summary["interaction"], slow.summary["interaction"], strict=True):
        assert x["frame"] == y["frame"]
        assert x["force_max_n"] == pytest.approx(y["force_max_n"], abs=RUN_TOL)
    np.testing.assert_allclose(fast.taught["positions"], slow.taught["positions"], atol=RUN_TOL)
    assert fast.taught["interaction"] == slow.taught["interaction"]
