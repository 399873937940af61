"""a-elbow: the elbow taught away from an obstacle in three iterations under TTC, then a
null-space primitive drives it autonomously ([Saveriano2015] V-A.2, Figs. 4-5).

Pipeline (the files in the folder)::

    kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json
    kinteach run --robot lwr4 --primitive pick.r1.json --controller ttc --scene S \\
        -o before.mcap                                         # the elbow passes the ball
    kinteach run ... --teach-script push.toml -o teach1.mcap
    kinteach learn teach1.mcap --frame elbow --states 7 -o elbow.r1.json
    for i in 2 3: kinteach run ... --nullspace elbow.r$((i-1)).json \\
        --teach-script push.toml -o teach$i.mcap
        kinteach refine elbow.r$((i-1)).json teach$i.mcap --eta 0.9 -o elbow.r$i.json
    kinteach run ... --nullspace elbow.r3.json -o final.mcap   # autonomous

S = ``teach/a_elbow.scene.toml`` (a ball in the forearm's late path: the run before teaching
hits it at ~8 s, Fig. 5a); the
teacher (``push.toml``, written here from ``before.mcap``) pushes the forearm end with 10 N
along its self-motion direction away from the ball from 5.4 to 7 s; f_i/f_s = 5/15 N, so
T_ic runs in the null space of T_ee ([T_ee, T_ic, T_ns] once a null-space primitive runs).
EE errors are tracking errors against the EE primitive's reference (the same in every run).
The refinements use the run log's elbow motion and its interaction mask (``--window`` auto).
A person's push is not a clean step: it fluctuates by +-4 N at 6 Hz (:data:`TREMOR`), from the
touch to 0.4 s after the step ends, so the force crosses f_i several times as the hand presses
and lets go. Claims, each with its control (which must fail): every refinement changes the
elbow primitive (control: eta = 0; the same refinements from a run without the push change it
as much, reported, not claimed); the autonomous run clears the ball that the run before
teaching hits, and its clearance grows by > 3 cm (controls: the run before teaching; no
teacher, a null-space primitive learned the same way from the run without the push); the EE
tracking error stays < 3 mm while teaching and after (control: the same push with T_ic first
and eq. 6 in 3-D, T_ee's priority off); the elbow primitive before 5.4 s is unchanged by the
refinements (< 1 mm; control: no correction window); no chatter in the taught runs (control:
taught run 1 with the anti-chatter rule off).
``short`` changes nothing (ten runs of ~12 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
    N_STATES,
    CpuClock,
    generated,
    joint_config_at,
    learn_pick,
    max_distance,
    no_chatter_claim,
    paper_settings,
    push_script,
    read_series,
    refine_step,
    require_ttc,
    run_logged,
    selfmotion_direction,
    shipped,
    switching_note,
)
from kinteach.experiments.report import Report, claim, experiment_report
from kinteach.experiments.snapshots import snapshot_figure

NAME = "a-elbow"
TITLE = "elbow taught away from an obstacle in three iterations; null-space primitive"
PAPER = "seed 000 V-A.2, Figs. 4-5"

ETA = 0.9
T_TEACH_S = 5.4
SCENE = "a_elbow.scene.toml"
PUSH_N = 10.0  # between f_i = 5 N and f_s = 15 N: T_ic in the null space of T_ee
PUSH_S = (5.4, 7.0)  # s
EE_ERROR_M = 0.003
CLEARANCE_GAIN_M = 0.03  # the autonomous run clears the ball by this much more than before
UNCHANGED_M = 0.001
SNAPSHOT_S = 9.0  # s: Fig. 5's snapshots (the ball is hit at ~8 s before teaching)
CHANGED_M = 0.005  # m: a refinement "changes the elbow primitive" by at least this much
COLLISION_TOL_M = 1e-4  # m, kinteach.sim.clearance: closer than this is a collision
BLEND = "smooth"  # the elbow primitive's blend (GENERATION_NOTE)
METHOD = "continuous"  # the runs' generation (GENERATION_NOTE: why not seed 000's duration)
TREMOR = (4.0, 6.0)  # N, Hz: the fluctuation of the teacher's push (common.push_script)
PRIORITY_OFF = {"f_s": 5.0, "interaction": "full"}  # T_ic first at once, eq. 6 in 3-D
PRIORITY_OFF_TEXT = "T_ee's priority off: f_s = f_i = 5 N (T_ic first), eq. 6 read in 3-D"
GENERATION_NOTE = (
    "settings: raw time (the paper's); the pick primitive with eq. 1 as printed, the elbow "
    "primitive with kinteach's smooth blend (with eq. 1 the split state's Gaussian "
    "responsibilities reach before the window: elbow.r2 departed from elbow.r1 at 5.17 s, "
    "before the 5.54 s touch); generation: the continuous method on raw time ([Lee2011] "
    "IV-B) for the runs and the claims, not seed 000's duration method: its expected stays "
    "1 / (1 - a_ii) make the elbow primitive (learned from one 13.4 s taught run) 15.4 s long "
    "against the pick primitive's 12.4 s, and with it the autonomous run's EE error reached "
    "2.7 mm (against 0.3 mm) and the ball clearance 58 mm (against 134 mm; measured, short "
    "setting)"
)


def _clearance(r) -> float:
    return float(r.summary["obstacles"]["ball"]["min_clearance_m"])


def _taught_error(s) -> float:
    """Max EE tracking error ||x - x_d|| [m] while the teacher acts."""
    e = s.error("ee")
    return float(np.nanmax(e[s.mask])) if s.mask.any() else 0.0


def _changes(prims) -> list[float]:
    """max_t ||g_{i+1}(t) - g_i(t)|| [m] of the generated elbow motion, per refinement."""
    g = [generated(p, dt=0.001, method=METHOD) for p in prims]
    return [max_distance(a.mean, b.mean) for a, b in zip(g, g[1:], strict=False)]


def _before(a, b, t_end: float) -> float:
    g1, g3 = generated(a, dt=0.001, method=METHOD), generated(b, dt=0.001, method=METHOD)
    n = min(len(g1.t), len(g3.t))
    pre = g1.t[:n] < t_end
    return float(np.max(np.linalg.norm(g1.mean[:n][pre] - g3.mean[:n][pre], axis=1)))


def _executed_before(a, b, t_end: float) -> float:
    """max ||elbow_a(t) - elbow_b(t)|| [m] over the executed samples before ``t_end``."""
    m = min(len(a.t), len(b.t))
    pre = a.t[:m] < t_end
    return float(np.max(np.linalg.norm(a.pos["elbow"][:m][pre] - b.pos["elbow"][:m][pre], axis=1)))


def run(out_dir: Path, *, short: bool) -> Report:
    """Teach the elbow three times, learn and refine its primitive, run it, and the controls
    (module docstring)."""
    from kinteach.demo.types import Demo
    from kinteach.experiments.chatter import RULE_OFF, switching
    from kinteach.experiments.figures_a import iterations_figure, lineage_figure
    from kinteach.primitive import save_primitive
    from kinteach.primitive.ops import learn_primitive
    from kinteach.record import read_run_demo

    require_ttc(NAME)
    clock = CpuClock()
    _, prim_path, _, _ = learn_pick(out_dir)
    scene = shipped("teach", SCENE)
    common = {"primitive": prim_path, "controller": "ttc", "scene": scene, "method": METHOD}
    before = run_logged(out_dir, "before", **common)
    s_before = read_series(before.log)
    runs = [("before teaching", s_before)]
    t_mid = 0.5 * (PUSH_S[0] + PUSH_S[1])
    d, _ = selfmotion_direction(joint_config_at(before.log, t_mid), prefer=(0.0, -1.0, 0.0))
    teach = out_dir / "push.toml"
    teach.write_text(push_script(
        "push the forearm away from the ball along the elbow's self-motion (a-elbow)",
        direction=d, magnitude=PUSH_N, start=PUSH_S[0], stop=PUSH_S[1], tremor=TREMOR,
        why=("[Saveriano2015] V-A.2 (a-elbow), written by the experiment: 10 N at the end of "
             "link_4 (where the\nestimator puts the contact, so it reads 10 N), along the "
             f"forearm point's self-motion at {t_mid:g} s in\nbefore.mcap, toward -y (away "
             "from the ball): compatible with the EE task, below f_s;\na person's push "
             f"fluctuates: +-{TREMOR[0]:g} N at {TREMOR[1]:g} Hz (the tremor pulses below)."),
    ))  # fmt: skip
    taught = run_logged(out_dir, "teach1", teach_script=teach, **common)
    runs.append(("taught run 1", read_series(taught.log)))
    demos: list[Demo] = [read_run_demo(taught.log, frame="elbow")]
    ns, _ = learn_primitive(demos[:1], n_states=N_STATES, name="elbow", frame="elbow",
                            **paper_settings(BLEND))  # fmt: skip
    save_primitive(ns, out_dir / "elbow.r1.json", force=True)
    prims = [ns]
    ee_errors = [_taught_error(runs[-1][1])]
    sw = [switching(taught.summary, runs[-1][1])]
    windows = []
    for i in (2, 3):
        r = run_logged(
            out_dir,
            f"teach{i}",
            teach_script=teach,
            nullspace=out_dir / f"elbow.r{i - 1}.json",
            **common,
        )
        s_i = read_series(r.log)
        runs.append((f"taught run {i}", s_i))
        ee_errors.append(_taught_error(s_i))
        sw.append(switching(r.summary, s_i))
        demos.append(read_run_demo(r.log, frame="elbow"))
        new, rep = refine_step(prims[-1], demos[-1], eta=ETA, out_path=out_dir / f"elbow.r{i}.json")
        windows.append(rep.window)
        prims.append(new)
    final = run_logged(out_dir, "final", nullspace=out_dir / "elbow.r3.json", **common)
    s_final = read_series(final.log)
    runs.append(("autonomous (elbow.r3)", s_final))
    ee_auto = float(np.nanmax(s_final.error("ee")))

    # controls: no window on the same taught runs' demos; T_ee's priority off
    # (T_ic first, eq. 6 read in 3-D) under the same push; the anti-chatter rule off
    # no teacher: elbow.r1 run without the push, refined with it in the same windows
    c_free = run_logged(
        out_dir, "control_untaught_ns1", nullspace=out_dir / "elbow.r1.json", **common
    )
    free_demo = read_run_demo(c_free.log, frame="elbow")
    c_un = [ns]
    for i, w in enumerate(windows, start=2):
        c_un.append(
            refine_step(
                c_un[-1],
                free_demo,
                eta=ETA,
                window=w or "auto",
                out_path=out_dir / f"control_untaught.r{i}.json",
            )[0]
        )
    c_eta = [ns]
    c_win = [ns]
    for i, demo in enumerate(demos[1:], start=2):
        c_eta.append(
            refine_step(c_eta[-1], demo, eta=0.0, out_path=out_dir / f"control_eta0.r{i}.json")[0]
        )
        c_win.append(
            refine_step(
                c_win[-1],
                demo,
                eta=ETA,
                window="all",
                out_path=out_dir / f"control_nowindow.r{i}.json",
            )[0]
        )
    c_prio = run_logged(
        out_dir, "control_tic_first", teach_script=teach, controller_options=PRIORITY_OFF, **common
    )
    c_ee = _taught_error(read_series(c_prio.log))
    c_final = run_logged(
        out_dir, "control_nowindow_final", nullspace=out_dir / "control_nowindow.r3.json", **common
    )
    ran_before = _executed_before(runs[2][1], s_final, T_TEACH_S)
    c_ran_before = _executed_before(runs[2][1], read_series(c_final.log), T_TEACH_S)
    c_chat = run_logged(
        out_dir, "control_chatter_teach1", teach_script=teach, controller_options=RULE_OFF, **common
    )
    c_sw = switching(c_chat.summary, read_series(c_chat.log))
    # no teacher: a null-space primitive learned (the same way) from the run without the push
    ns0, _ = learn_primitive(
        [read_run_demo(before.log, frame="elbow")],
        n_states=N_STATES,
        name="elbow",
        frame="elbow",
        **paper_settings(BLEND),
    )
    save_primitive(ns0, out_dir / "control_untaught.r1.json", force=True)
    c_untaught = run_logged(
        out_dir, "control_untaught_final", nullspace=out_dir / "control_untaught.r1.json", **common
    )

    changes, c_changes, un_changes = _changes(prims), _changes(c_eta), _changes(c_un)
    changed = _before(prims[0], prims[-1], T_TEACH_S)
    c_changed = _before(c_win[0], c_win[-1], T_TEACH_S)
    c0, cN, cU = _clearance(before), _clearance(final), _clearance(c_untaught)
    untaught = "no teacher: the null-space primitive learned from the run without the push"
    claims = (
        claim(
            "each_iteration_changes_the_elbow",
            "every refinement changes the generated "
            "elbow motion: the smallest of max |elbow.r(i+1) - elbow.r(i)| over i = 1, 2",
            "three taught iterations refine the null-space primitive (Fig. 4)",
            min(changes),
            "m",
            above=CHANGED_M,
            control=("eta = 0 (no refinement) on the same taught runs", min(c_changes)),
        ),
        claim(
            "clearance_gain",
            "ball clearance: autonomous run minus the run before teaching",
            "collision-free after three iterations",
            cN - c0,
            "m",
            above=CLEARANCE_GAIN_M,
            control=(untaught, cU - c0),
        ),
        claim(
            "autonomous_clear",
            "the autonomous run does not touch the ball (min clearance)",
            "avoids the collision (Fig. 5c)",
            cN,
            "m",
            above=COLLISION_TOL_M,
            control=("no null-space primitive: the run before teaching (Fig. 5a)", c0),
        ),
        claim(
            "ee_error",
            "EE tracking error while teaching (max over the three taught runs' "
            "interaction) and after (the autonomous run with --nullspace)",
            "EE task kept while the elbow is taught (< 3 mm)",
            max(*ee_errors, ee_auto),
            "m",
            below=EE_ERROR_M,
            control=(PRIORITY_OFF_TEXT + ", taught run 1", c_ee),
        ),
        claim(
            "before_interaction_unchanged",
            f"elbow primitive before {T_TEACH_S:g} s: largest change elbow.r1 -> elbow.r3",
            "first 5.4 s left unchanged",
            changed,
            "m",
            below=UNCHANGED_M,
            control=("no correction window (--window all)", c_changed),
        ),
        claim(
            "executed_before_unchanged",
            f"executed elbow motion before {T_TEACH_S:g} s: "
            "taught run 2 (elbow.r1) vs the autonomous run (elbow.r3)",
            "first 5.4 s left unchanged",
            ran_before,
            "m",
            below=UNCHANGED_M,
            control=(
                "no correction window: the autonomous run of control_nowindow.r3",
                c_ran_before,
            ),
        ),
        no_chatter_claim("the three taught runs", sw, c_sw, "taught run 1"),
    )
    figs = ["fig4_elbow_primitive.png", "fig4_elbow_iterations.png"]
    lineage_figure(prims, demos, out_dir / figs[0])
    iterations_figure(
        runs,
        out_dir / figs[1],
        frame="elbow",
        axes_idx=(0, 1, 2),
        mark_t=T_TEACH_S,
        title="elbow x, y, z against time per iteration",
    )
    notes = [
        GENERATION_NOTE,
        f"ball clearance before {c0 * 1e3:.1f} mm (collided "
        f"{before.summary['obstacles']['ball']['collided']}), autonomous {cN * 1e3:.1f} mm",
        f"push direction {np.round(d, 4).tolist()}, {PUSH_N:g} N, {PUSH_S[0]:g}-{PUSH_S[1]:g} s",
        "elbow primitive change per refinement: " + ", ".join(f"{c * 1e3:.1f} mm" for c in changes),
        "EE tracking error while taught per run: "
        + ", ".join(f"{e * 1e3:.2f} mm" for e in ee_errors)
        + f"; autonomous {ee_auto * 1e3:.2f} mm; before teaching "
        f"{before.summary['frames']['ee']['error_max_m'] * 1e3:.2f} mm (it hits the ball)",
        switching_note(sw, c_sw)
        + f"; the push fluctuates +-{TREMOR[0]:g} N at {TREMOR[1]:g} Hz (a person's hand: "
        "without it the push never hovers near a threshold and the rule without its "
        "anti-chatter design switched as few times, so the claim could not fail)",
        "not claimed, measured: the same refinements (eta, windows) from a run of elbow.r1 "
        "without the push change the elbow primitive by "
        + ", ".join(f"{c * 1e3:.1f} mm" for c in un_changes)
        + " (the executed elbow differs from elbow.r1's generation), as much as the taught "
        "ones: the size of a change does not show the teacher's part; clearance_gain does",
        f"control without a teacher: ball clearance {cU * 1e3:.1f} mm (the contact in the "
        "run it learned from deflected the elbow, so it clears the ball by a little; the "
        "gain over the untaught run is the claim)",
    ]
    try:  # Fig. 5: the robot at 9 s before teaching, while taught, autonomous (kinteach.render)
        snapshot_figure((before.log, taught.log, final.log), [SNAPSHOT_S],
                        out_dir / "fig5_snapshots.png", stack="columns")  # fmt: skip
        figs.append("fig5_snapshots.png")
        notes.append(
            f"fig5_snapshots.png: (a) before teaching, (b) taught run 1, (c) autonomous, "
            f"each at {SNAPSHOT_S:g} s (kinteach.render replays the log without the "
            "scene's obstacles: the ball is not drawn)"
        )
    except Exception as e:
        notes.append(f"snapshot skipped: {type(e).__name__}: {e}")
    series = {
        "clearance_before_m": c0,
        "clearance_final_m": cN,
        "ee_error_max_m": ee_errors,
        "elbow_change_m": changes,
        "switching": [[x.transitions, x.reversals] for x in sw],
    }
    return experiment_report(
        __name__, short, claims, figs, notes, cpu_s=clock.elapsed, series=series
    )
