"""``TTCCore`` (TTC's tasks, stacks, blend and speed limit in C) against the Python laws of
``TTCController`` it replaces: step by step on random states and force estimates, and a whole
run."""

from __future__ import annotations

import os
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import pytest
from native_recipes import sim_recipes

from kinteach import native
from kinteach.estimation.estimator import ForceEstimate

K = native.kernels()
pytestmark = pytest.mark.skipif(
    K is None and not os.environ.get("CI"), reason="C kernels not built (KINTEACH_NATIVE=0?)"
)
STEP_TOL = 1e-9  # Nm: the same formulas; frame Jacobians from data.J round differently (1e-16)
RUN_TOL = 1e-9  # m: a 1 s run under a push stays this close
STEPS = 400
LINKS = ("link_2", "link_4", "link_6", "link_7")


def _config(options: dict, nullspace: bool, duration: float = 1.0, script: Path | None = None):
    from kinteach.sim.config import RunConfig

    h = sim_recipes()  # tests/sim/conftest.py's primitive recipes
    p0 = h.home_ee_position()
    prim = h.line_primitive(p0, p0 + np.array([0.05, -0.04, 0.03]), duration=duration)
    ns = None
    if nullspace:
        e0 = h.home_ee_position(frame="elbow")
        ns = h.line_primitive(e0, e0 + np.array([0.0, 0.04, 0.0]), duration=duration,
                              frame="elbow")  # fmt: skip
    return RunConfig("lwr4", prim, controller="ttc", nullspace=ns, duration=duration,
                     teach_script=script, controller_options=options)  # fmt: skip


def _pair(options: dict, nullspace: bool):
    """Two prepared setups of the same TTC run: one with the core, one with the Python laws
    in their numpy form (built inside ``native.numpy_only()``, the reference)."""
    from kinteach.sim.setup import prepare

    a = prepare(_config(options, nullspace))
    with native.numpy_only():
        b = prepare(_config(options, nullspace))
    assert not b.controller.uses_core
    assert a.controller.uses_core or options.get("feedback") == "commanded"
    return a, b


def _links(model) -> list[str]:
    names = {f.name for f in model.frames}
    return [n for n in LINKS if n in names]


def _step_both(a, b) -> None:
    """Step both setups at the same random states (joint speed limits reached at many) and
    random estimates (no contact, weak and strong pushes on four links, estimates missing for
    a step); their torques and commanded qdot must agree at every step."""
    import pinocchio as pin

    robot = a.robot
    links = _links(a.pin_model)
    rng = np.random.default_rng(7)
    ests = [s.controller.ctx.estimator for s in (a, b)]  # RunEstimator: its .last is read
    q = np.array(robot.home, dtype=float)
    link, magnitude = None, 0.0
    for k in range(STEPS):
        if k % 25 == 0:  # a new push (or none) every 25 steps
            link = links[rng.integers(len(links))] if rng.random() < 0.8 else None
            magnitude = float(rng.uniform(0.0, 30.0))
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
        q = np.clip(q + 0.02 * rng.standard_normal(7), robot.q_min, robot.q_max)
        qd = 0.3 * rng.standard_normal(7)
        missing = rng.random() < 0.05
        for s, e in zip((a, b), ests, strict=True):
            pin.computeAllTerms(s.pin_model, s.pin_data, q, qd)
            pin.updateFramePlacements(s.pin_model, s.pin_data)
            if link is None or missing:
                e.last = None
            else:
                fid = s.pin_model.getFrameId(link)
                point = s.pin_data.oMf[fid].translation + 0.01
                e.last = ForceEstimate(np.zeros(7), link, point.copy(),
                                       magnitude * direction, "ee")  # fmt: skip
        t = k * 1e-3
        tau_a = a.controller.step(t, q, qd)
        tau_b = b.controller.step(t, q, qd)
        np.testing.assert_allclose(tau_a, tau_b, rtol=0, atol=STEP_TOL)
        qdot_a, qdot_b = a.controller.telemetry()["qdot_cmd"], b.controller.telemetry()["qdot_cmd"]
        np.testing.assert_allclose(qdot_a, qdot_b, rtol=0, atol=STEP_TOL)


@pytest.mark.parametrize(
    ("options", "nullspace"),
    [
        ({}, False),
        ({"interaction": "full"}, False),
        ({}, True),
        ({"interaction": "full", "ttc_order": 2, "f_s": 8.0}, True),
        ({"wait_for_touch": "both"}, False),
        ({"acceleration_feedforward": False}, True),
        ({"orientation": "pose"}, False),
        ({"orientation": "pose", "interaction": "full"}, True),
    ],
)
def test_core_steps_equal_the_python_laws(options: dict, nullspace: bool) -> None:
    """At random states (joint speed limits reached at many of them) and random estimates
    (no contact, weak and strong pushes on four links, estimates missing for a step), the
    core's torque, commanded qdot, weights, transitions and trace equal the Python path's."""
    a, b = _pair({**options, "record": True}, nullspace)
    _step_both(a, b)
    ca, cb = a.controller, b.controller
    assert ca.transitions == cb.transitions
    assert ca.transitions, "the pushes never switched the definition"
    assert (
        ca.summary()["ttc"]["time_in_definition_s"] == cb.summary()["ttc"]["time_in_definition_s"]
    )
    np.testing.assert_allclose(ca.trace["bound"], cb.trace["bound"], rtol=0, atol=STEP_TOL)
    np.testing.assert_allclose(ca.trace["w"], cb.trace["w"], rtol=0, atol=1e-15)
    limited = np.mean(np.array(cb.trace["bound"]) > np.array(cb.trace["qdot_norm"]) + 1e-9)
    assert limited > 0.1, "the speed limit was hardly exercised"
    ta, tb = ca.telemetry(), cb.telemetry()
    assert ta["ref"].keys() == tb["ref"].keys()
    for name in ta["ref"]:
        np.testing.assert_allclose(ta["ref"][name][0], tb["ref"][name][0], atol=1e-15)


@pytest.mark.parametrize("interaction", ["along_force", "full"])
def test_python_step_with_kernels_equals_its_numpy_form(interaction: str) -> None:
    """Where the core does not apply (``feedback = commanded``) the Python step runs with the
    C kernels' pieces (stacks, log3, push row, M qddot); it equals its numpy form step by
    step."""
    a, b = _pair({"feedback": "commanded", "interaction": interaction, "record": True}, True)
    assert not a.controller.uses_core
    _step_both(a, b)
    assert a.controller.transitions == b.controller.transitions
    np.testing.assert_allclose(a.controller.trace["bound"], b.controller.trace["bound"], rtol=0,
                               atol=STEP_TOL)  # fmt: skip


def test_core_is_not_used_where_it_does_not_apply() -> None:
    """``feedback = commanded`` (kinematics at q_d) runs the Python laws."""
    from kinteach.sim.setup import prepare

    s = prepare(_config({"feedback": "commanded"}, False))
    assert not s.controller.uses_core


@pytest.mark.slow
def test_a_ttc_run_gives_the_same_numbers_with_and_without_the_core(tmp_path: Path) -> None:
    """A 1 s elbow-teaching run (null-space primitive) under a 20 N push on the forearm: the
    summary (errors, transitions, time per definition) and the taught motion agree to 1e-9 m."""
    from kinteach.sim import simulate
    from kinteach.sim.setup import prepare

    script = tmp_path / "push.toml"
    script.write_text(
        '[[force]]\nframe = "elbow"\nstart = 0.2\nstop = 0.8\ndirection = [0.0, 1.0, 0.0]\n'
        "magnitude = 20.0\nfilter = { order = 2, cutoff_hz = 5.0 }\n"
    )
    results, used_core = {}, {}
    for mode in ("core", "python"):
        with native.numpy_only() if mode == "python" else nullcontext():  # built and reset
            s = prepare(_config({}, True, script=script))
            results[mode] = simulate(s)
        used_core[mode] = s.controller.uses_core
    a, b = results["core"].summary, results["python"].summary
    assert a["ttc"]["transitions"] == b["ttc"]["transitions"]
    assert a["ttc"]["time_in_definition_s"] == b["ttc"]["time_in_definition_s"]
    assert len(a["ttc"]["transitions"]) >= 2, "the push did not switch definitions"
    for name, e in a["frames"].items():
        assert e["error_max_m"] == pytest.approx(b["frames"][name]["error_max_m"], abs=RUN_TOL)
    np.testing.assert_allclose(results["core"].taught["positions"],
                               results["python"].taught["positions"], atol=RUN_TOL)  # fmt: skip
    assert used_core == {"core": True, "python": False}  # the two runs took different paths


def test_bad_arguments_raise_instead_of_crashing() -> None:
    """Wrong shapes and types are errors naming the argument; the servo is set once."""
    a, _ = _pair({}, False)
    core = a.controller._core
    qdot = np.empty(7)
    with pytest.raises(ValueError, match="active"):
        core.step(np.ones(3) / 3, (), (0, 0, 0), (0, 0, 0), 0, qdot)
    with pytest.raises(ValueError, match="active"):
        core.step(np.ones(3) / 3, (2, 1), (0, 0, 0), (0, 0, 0), 0, qdot)
    with pytest.raises(ValueError, match="p_ref"):
        core.step(np.ones(3) / 3, (0,), (0, 0), (0, 0, 0), 0, qdot)
    with pytest.raises(ValueError, match="qdot"):
        core.step(np.ones(3) / 3, (0,), (0, 0, 0), (0, 0, 0), 0, np.empty(6))
    with pytest.raises(ValueError, match="w"):
        core.step(np.ones(2), (0,), (0, 0, 0), (0, 0, 0), 0, qdot)
    with pytest.raises(IndexError):
        core.contact(99, np.zeros(3), np.zeros(3))
    with pytest.raises(RuntimeError, match="already"):
        core.servo(a.pin_data.g, a.pin_data.M, *([np.ones(7)] * 4), 1e-3, True)
    with pytest.raises(ValueError, match="tau"):
        core.step(np.ones(3) / 3, (0,), (0, 0, 0), (0, 0, 0), 0, qdot, *([np.zeros(7)] * 4),
                  np.zeros(6), np.zeros(7))  # fmt: skip
    with pytest.raises(TypeError):
        K.TTCCore()
    with pytest.raises(ValueError, match="task code"):
        K.TTCCore(a.pin_data.J, (np.zeros(3), np.eye(3)), np.eye(3), np.ones(7), None, (),
                  ((0, 2),), True, (1, 1, 1, 1, 0.1, 1e-9, 1), None)  # fmt: skip


def test_core_brakes_at_the_joint_limits_as_the_python_laws() -> None:
    """With the servo's reference 0.01-0.05 rad inside the upper limits, the core's commanded
    qdot equals the Python path's, and no joint moves toward its limit faster than its distance
    over LIMIT_BRAKE_S (the brake acts: some joint is slowed)."""
    from kinteach.control.ttc_controller import LIMIT_BRAKE_S

    a, b = _pair({"record": True}, False)
    robot = a.robot
    q0 = np.array(robot.home, dtype=float)
    q0[[1, 3, 5]] = robot.q_max[[1, 3, 5]] - np.array([0.01, 0.03, 0.05])
    rng = np.random.default_rng(3)
    braked = 0
    for s in (a, b):
        s.controller.reset(0.0, q0, np.zeros(7))
    import pinocchio as pin

    for k in range(50):
        q = q0 + 0.005 * rng.standard_normal(7)
        qd = 0.1 * rng.standard_normal(7)
        for s in (a, b):
            s.controller.ctx.estimator.last = None
            pin.computeAllTerms(s.pin_model, s.pin_data, q, qd)
            pin.updateFramePlacements(s.pin_model, s.pin_data)
        q_d = a.controller.servo.q_d.copy()
        ta, tb = a.controller.step(k * 1e-3, q, qd), b.controller.step(k * 1e-3, q, qd)
        np.testing.assert_allclose(ta, tb, rtol=0, atol=STEP_TOL)
        qdot = a.controller.telemetry()["qdot_cmd"]
        np.testing.assert_allclose(qdot, b.controller.telemetry()["qdot_cmd"], rtol=0,
                                   atol=STEP_TOL)  # fmt: skip
        hi = (a.controller.servo.q_max - q_d) / LIMIT_BRAKE_S
        assert np.all(qdot <= hi + 1e-12)
        braked += int(np.any(np.isclose(qdot, hi, rtol=0, atol=1e-12)))
    assert braked > 0, "the brake never acted"
