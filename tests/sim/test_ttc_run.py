"""TTC in the closed loop (``--controller ttc``): priorities under a push, Theorem 1, smooth
transitions, summary/log contents, grasp by touch. [Saveriano2015] IV-V."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.sim.config import RunConfig

# The forearm point where the estimator's contact model (the end of the touched link, here
# link_4's end = the A5 origin) is exact; a push at the elbow origin (A4) lies on the A3 axis and
# is read as a 2x larger force at the end of link_2 (see the report of the TTC work).
FOREARM = 'frame = "link_4"\npoint = [0.0, 0.0, 0.2]\n'
PUSH_S = (0.3, 1.3)  # s, push window
RUN_S = 1.8  # s of sim per run
EE_DRIFT_M = 1e-3  # issue 4: a push below f_s moves only the null space
ELBOW_MOVES_M = 5e-3  # ... yet the elbow does move (10 N, 1 s, c = 0.005 -> up to 5 cm/s)
FOLLOW_M = 0.02  # above f_s the EE follows the push by centimetres
STRONG_EE_DRIFT_M = 1.5e-3  # 25 N on the forearm, T_ic first (1-D): the servo's deflection only
ACROSS_M = 5e-3  # a strong EE push (1-D T_ic): motion across the push held by T_ee
SIMPLEX = 1e-12  # weights: rounding over a few thousand steps
NORM_SLACK = 1e-12  # Theorem 1 up to rounding in the blend


def _push_script(tmp_path, magnitude: float, name: str = "push.toml"):
    p = tmp_path / name
    p.write_text(
        f'name = "forearm push"\n[[force]]\n{FOREARM}start = {PUSH_S[0]}\nstop = {PUSH_S[1]}\n'
        f'direction = [0.0, 1.0, 0.0]\nmagnitude = {magnitude}\nprofile = "step"\n'
        "filter = { order = 2, cutoff_hz = 2.0 }\n"
    )
    return p


def _run(prim, script, **options):
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    cfg = RunConfig(
        robot="lwr4", primitive=prim, controller="ttc", teach_script=script, duration=RUN_S,
        controller_options={"record": True, **options},
    )  # fmt: skip
    setup = prepare(cfg)
    elbow0 = setup.pin_data.oMf[setup.frame_ids["elbow"]].translation.copy()
    result = simulate(setup)
    return setup, result, elbow0


@pytest.fixture(scope="module")
def weak(still_primitive, tmp_path_factory):
    """10 N on the forearm: between f_i = 5 N and f_s = 15 N."""
    return _run(still_primitive, _push_script(tmp_path_factory.mktemp("weak"), 10.0))


@pytest.fixture(scope="module")
def strong(still_primitive, tmp_path_factory):
    """25 N on the forearm: above f_s (default interaction reading, along_force)."""
    return _run(still_primitive, _push_script(tmp_path_factory.mktemp("strong"), 25.0))


@pytest.fixture(scope="module")
def strong_full(still_primitive, tmp_path_factory):
    """25 N on the forearm, interaction = full (3-D T_ic)."""
    return _run(still_primitive, _push_script(tmp_path_factory.mktemp("full"), 25.0),
                interaction="full")  # fmt: skip


@pytest.fixture(scope="module")
def ee_strong(still_primitive, tmp_path_factory):
    """25 N on the end effector along +y (default reading)."""
    p = tmp_path_factory.mktemp("ee") / "push.toml"
    p.write_text(
        f'name = "ee push"\n[[force]]\nframe = "ee"\nstart = {PUSH_S[0]}\nstop = {PUSH_S[1]}\n'
        'direction = [0.0, 1.0, 0.0]\nmagnitude = 25.0\nprofile = "step"\n'
        "filter = { order = 2, cutoff_hz = 2.0 }\n"
    )
    return _run(still_primitive, p)


def test_weak_push_moves_only_the_null_space(weak) -> None:
    """[T_ee, T_ic]: the EE stays within 1 mm of its reference while the elbow moves."""
    setup, result, elbow0 = weak
    ttc = result.summary["ttc"]
    assert ttc["time_in_definition_s"]["[T_ee, T_ic]"] > 0.5
    assert ttc["time_in_definition_s"]["[T_ic, T_ee]"] == 0.0
    assert result.summary["frames"]["ee"]["error_max_m"] < EE_DRIFT_M
    elbow1 = setup.pin_data.oMf[setup.frame_ids["elbow"]].translation
    assert np.linalg.norm(elbow1 - elbow0) > ELBOW_MOVES_M


def _swapped(result) -> dict:
    ttc = result.summary["ttc"]
    tos = [tr["to"] for tr in ttc["transitions"]]
    assert tos[:2] == ["[T_ee, T_ic]", "[T_ic, T_ee]"]
    assert ttc["time_in_definition_s"]["[T_ic, T_ee]"] > 0.5
    assert all(tr["force_n"] >= 0.0 for tr in ttc["transitions"])
    return ttc


def _moved(setup, elbow0) -> float:
    return float(np.linalg.norm(setup.pin_data.oMf[setup.frame_ids["elbow"]].translation - elbow0))


def test_strong_forearm_push_swaps_priorities_and_the_self_motion_absorbs_it(strong, weak) -> None:
    """Above f_s the rule reaches [T_ic, T_ee]. With the 1-D reading (along_force) the stack
    has 1 + 6 = 7 rows on 7 DoF: T_ic first drives the forearm along the push faster than the
    weak push did, and the EE task is still met (EE within 1.5 mm: the servo's deflection)."""
    setup, result, elbow0 = strong
    ttc = _swapped(result)
    assert ttc["interaction"] == "along_force"
    assert setup.controller.opts.f_s == ttc["f_s"] == 15.0
    assert _moved(setup, elbow0) > 1.5 * _moved(weak[0], weak[2])
    assert result.summary["frames"]["ee"]["error_max_m"] < STRONG_EE_DRIFT_M


def test_strong_forearm_push_full_reading_displaces_the_ee(strong_full) -> None:
    """With the 3-D reading (full) T_ic also holds the forearm point still across the push:
    3 + 6 = 9 rows on 7 DoF conflict, and T_ic first makes the EE give (> 2 cm)."""
    setup, result, _ = strong_full
    assert _swapped(result)["interaction"] == "full"
    assert result.summary["frames"]["ee"]["error_max_m"] > FOLLOW_M


def test_strong_ee_push_moves_the_ee_along_the_push(ee_strong) -> None:
    """A strong push on the EE conflicts with T_ee by construction: with T_ic first the EE
    follows the push (+y by centimetres) and barely moves across it (x, z)."""
    setup, result, _ = ee_strong
    _swapped(result)
    P = np.array(result.taught["positions"])
    d = P - P[0]
    assert d[:, 1].max() > FOLLOW_M
    assert np.abs(d[:, [0, 2]]).max() < ACROSS_M


@pytest.mark.parametrize("which", ["weak", "strong", "strong_full", "ee_strong"])
def test_weights_in_simplex_and_theorem_1_every_step(which, request) -> None:
    """w >= 0, sum w = 1 and ||qdot|| <= max_j ||qdot^j|| at every step of a run."""
    setup, _, _ = request.getfixturevalue(which)
    tr = setup.controller.trace
    W = np.array(tr["w"])  # (T, 3)
    assert W.min() >= 0.0
    assert np.abs(W.sum(axis=1) - 1.0).max() <= SIMPLEX
    qn, bound = np.array(tr["qdot_norm"]), np.array(tr["bound"])
    assert np.all(qn <= bound * (1.0 + NORM_SLACK) + 1e-15)
    assert np.count_nonzero((W > 1e-6).sum(axis=1) > 1) > 100  # transitions really blended


def test_no_jump_at_insertion_against_a_hard_switch(weak, still_primitive, tmp_path) -> None:
    """Around the insertion of T_ic the per-step change of the commanded qdot stays far below
    that of a (near) hard switch (settling 1 ms): the weights spread it over the transition."""
    setup, _, _ = weak
    hard_setup, _, _ = _run(still_primitive, _push_script(tmp_path, 10.0), ttc_settling=0.001)

    def worst(s) -> float:
        tr = s.controller.trace
        t0 = s.controller.transitions[0]["t"]
        t, Q = np.array(tr["t"]), np.array(tr["qdot"])
        sel = (t >= t0 - 0.01) & (t <= t0 + 0.2)
        return float(np.abs(np.diff(Q[sel], axis=0)).max())

    soft, hard = worst(setup), worst(hard_setup)
    assert soft < 0.2 * hard, (soft, hard)


def test_summary_and_log_carry_definitions_weights_transitions(
    weak, tmp_path, still_primitive
) -> None:
    """The summary lists the definitions, every transition (t, from, to, force) and the time per
    definition (summing to the run); the log's /ttc topic has the definition names and weights."""
    from kinteach.record import RunLog, open_run_log
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    _, result, _ = weak
    ttc = result.summary["ttc"]
    assert ttc["definitions"] == ["[T_ee]", "[T_ee, T_ic]", "[T_ic, T_ee]"]
    assert sum(ttc["time_in_definition_s"].values()) == pytest.approx(RUN_S, abs=1e-6)
    first = ttc["transitions"][0]
    assert first["from"] == "[T_ee]" and first["to"] == "[T_ee, T_ic]"
    assert PUSH_S[0] < first["t"] < PUSH_S[0] + 0.3 and first["force_n"] >= 5.0
    assert (ttc["f_i"], ttc["f_s"], ttc["c"]) == (5.0, 15.0, 0.005)
    # the log
    cfg = RunConfig(robot="lwr4", primitive=still_primitive, controller="ttc",
                    teach_script=_push_script(tmp_path, 10.0), duration=0.6)  # fmt: skip
    setup = prepare(cfg)
    out = tmp_path / "r.mcap"
    with open_run_log(out, metadata=setup.metadata) as log:
        simulate(setup, log)
    run = RunLog.open(out)
    s = run.series("/ttc")
    assert s["weights"].shape[1] == 3
    assert set(s["definition"].tolist()) <= set(ttc["definitions"])
    assert run.summary["ttc"]["definitions"] == ttc["definitions"]


def test_grasp_by_touch_stores_the_position_and_starts_from_it(
    moving_primitive, ee_home, tmp_path
) -> None:
    """wait_for_touch=start: the robot waits, a guide moves the EE 4 cm and lets go; the stored
    start is where the touch ended, the primitive then starts there and ends at its goal."""
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    target = ee_home + np.array([0.0, -0.04, 0.0])
    script = tmp_path / "grasp.toml"
    script.write_text(
        'name = "grasp"\n[[guide]]\nframe = "ee"\nstart = 0.1\nstop = 0.9\n'
        f"target = [{target[0]}, {target[1]}, {target[2]}]\nstiffness = 2000.0\n"
        "damping = 60.0\nmax_force = 40.0\nramp = 0.1\n"
    )
    cfg = RunConfig(robot="lwr4", primitive=moving_primitive, controller="ttc",
                    teach_script=script, duration=2.8,
                    controller_options={"wait_for_touch": "start"})  # fmt: skip
    setup = prepare(cfg)
    result = simulate(setup)
    touch = result.summary["ttc"]["touch"]
    start = np.array(touch["start"])
    assert np.linalg.norm(start - target) < 4e-3  # 4 N / 2000 N/m = 2 mm short, plus lag
    t0 = touch["primitive_t0"]
    assert 0.5 < t0 < 1.5
    t = np.array(result.taught["t"])
    P = np.array(result.taught["positions"])
    at0 = P[np.searchsorted(t, t0)]
    assert np.linalg.norm(at0 - start) < 2e-3
    goal = setup.driven[0].reference.table[0][-1]
    assert np.linalg.norm(P[-1] - goal) < 3e-3
    assert result.summary["frames"]["ee"]["error_max_m"] < 5e-3  # against the adapted reference
