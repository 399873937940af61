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

S = ``teach/a_elbow.scene.toml`` (a ball on the +y side of the elbow's late path); the
teacher (``push.toml``, written here from ``before.mcap``) pushes the forearm end with 10 N
along its self-motion direction away from the ball from 5.4 to 7 s; f_i/f_s = 5/15 N, so
T_ic runs in the null space of T_ee ([T_ee, T_ic, T_ns] once a null-space primitive runs).
EE errors are deviations from the run before teaching (what the teaching changed).
The refinements use the run log's elbow motion and its interaction mask (``--window`` auto).
Claims: the obstacle clearance grows from the first run to the autonomous one; the EE error
stays < 3 mm in the taught and autonomous runs; the elbow primitive before 5.4 s is unchanged
by the refinements (< 1 mm). ``short`` changes nothing (five runs of ~12 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
    N_STATES,
    CpuClock,
    deviation_from,
    generated,
    joint_config_at,
    learn_pick,
    push_script,
    read_series,
    refine_step,
    require_ttc,
    run_logged,
    selfmotion_direction,
    shipped,
)
from kinteach.experiments.report import Report, claim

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


def _clearance(r) -> float:  # noqa: ANN001 - RunFiles
    return float(r.summary["obstacles"]["ball"]["min_clearance_m"])


def run(out_dir: Path, *, short: bool) -> Report:
    """Teach the elbow three times, learn and refine its primitive, run it (module docstring)."""
    from kinteach.demo.types import Demo
    from kinteach.experiments.figures_a import iterations_figure, lineage_figure
    from kinteach.primitive import save_primitive
    from kinteach.primitive.ops import learn_primitive
    from kinteach.record import read_run_demo

    require_ttc(NAME)
    clock = CpuClock()
    _, prim_path, _, _ = learn_pick(out_dir)
    scene = shipped("teach", SCENE)
    common = {"primitive": prim_path, "controller": "ttc", "scene": scene}
    before = run_logged(out_dir, "before", **common)
    s_before = read_series(before.log)
    runs = [("before teaching", s_before)]
    t_mid = 0.5 * (PUSH_S[0] + PUSH_S[1])
    d, _ = selfmotion_direction(joint_config_at(before.log, t_mid), prefer=(0.0, -1.0, 0.0))
    teach = out_dir / "push.toml"
    teach.write_text(push_script(
        "push the forearm away from the ball along the elbow's self-motion (a-elbow)",
        direction=d, magnitude=PUSH_N, start=PUSH_S[0], stop=PUSH_S[1],
        why=("[Saveriano2015] V-A.2 (a-elbow), written by the experiment: 10 N at the end of "
             "link_4 (where the\nestimator puts the contact, so it reads 10 N), along the "
             f"forearm point's self-motion at {t_mid:g} s in\nbefore.mcap, toward -y (away "
             "from the ball): compatible with the EE task, below f_s."),
    ))  # fmt: skip
    taught = run_logged(out_dir, "teach1", teach_script=teach, **common)
    runs.append(("taught run 1", read_series(taught.log)))
    demos: list[Demo] = [read_run_demo(taught.log, frame="elbow")]
    ns, _ = learn_primitive(demos[:1], n_states=N_STATES, name="elbow", frame="elbow")
    save_primitive(ns, out_dir / "elbow.r1.json", force=True)
    prims = [ns]
    s_t = runs[-1][1]
    ee_errors = [deviation_from(s_t, s_before, "ee", s_t.mask)]
    for i in (2, 3):
        r = run_logged(out_dir, f"teach{i}", teach_script=teach,
                       nullspace=out_dir / f"elbow.r{i - 1}.json", **common)
        s_i = read_series(r.log)
        runs.append((f"taught run {i}", s_i))
        ee_errors.append(deviation_from(s_i, s_before, "ee", s_i.mask))
        demos.append(read_run_demo(r.log, frame="elbow"))
        new, _ = refine_step(prims[-1], demos[-1], eta=ETA, out_path=out_dir / f"elbow.r{i}.json")
        prims.append(new)
    final = run_logged(out_dir, "final", nullspace=out_dir / "elbow.r3.json", **common)
    s_final = read_series(final.log)
    runs.append(("autonomous (elbow.r3)", s_final))
    ee_auto = deviation_from(s_final, s_before, "ee", np.ones(len(s_final.t), dtype=bool))

    g1, g3 = generated(prims[0], dt=0.001), generated(prims[-1], dt=0.001)
    n = min(len(g1.t), len(g3.t))
    pre = g1.t[:n] < T_TEACH_S
    changed = float(np.max(np.linalg.norm(g1.mean[:n][pre] - g3.mean[:n][pre], axis=1)))
    c0, cN = _clearance(before), _clearance(final)
    claims = (
        claim("clearance_gain", "ball clearance: autonomous run minus the run before teaching",
              "collision-free after three iterations", cN - c0, "m", above=CLEARANCE_GAIN_M),
        claim("autonomous_clear", "the autonomous run does not touch the ball (min clearance)",
              "avoids the collision", cN, "m", above=0.0),
        claim("ee_error_teaching", "EE error caused by teaching: max deviation from the run "
              "before teaching, during the interaction, over the three taught runs",
              "EE task kept while the elbow is taught", max(ee_errors), "m", below=EE_ERROR_M),
        claim("ee_error_autonomous", "EE path of the autonomous run with --nullspace: max "
              "deviation from the run before teaching", "EE task intact", ee_auto, "m",
              below=EE_ERROR_M),
        claim("before_interaction_unchanged", f"elbow primitive before {T_TEACH_S:g} s: largest "
              "change elbow.r1 -> elbow.r3", "first 5.4 s left unchanged", changed, "m",
              below=UNCHANGED_M),
    )
    figs = ["fig4_elbow_primitive.png", "fig4_elbow_iterations.png"]
    lineage_figure(prims, demos, out_dir / figs[0])
    iterations_figure(runs, out_dir / figs[1], frame="elbow", axes_idx=(0, 1, 2),
                      mark_t=T_TEACH_S, title="elbow x, y, z against time per iteration")
    notes = [f"ball clearance before {c0 * 1e3:.1f} mm, autonomous {cN * 1e3:.1f} mm",
             f"push direction {np.round(d, 4).tolist()}, {PUSH_N:g} N, "
             f"{PUSH_S[0]:g}-{PUSH_S[1]:g} s",
             "EE tracking error max (against each run's own reference): before "
             f"{before.summary['frames']['ee']['error_max_m'] * 1e3:.1f} mm, autonomous "
             f"{final.summary['frames']['ee']['error_max_m'] * 1e3:.1f} mm",
             "EE deviation from the run before teaching per taught run: "
             + ", ".join(f"{e * 1e3:.1f} mm" for e in ee_errors)]
    try:
        from kinteach.experiments.figures_a import render_snapshots
        from kinteach.record import RunLog
        from kinteach.sim.scene import load_scene

        qs = []
        for label, log in (("(a) before", before.log), ("(b) teaching", taught.log),
                           ("(c) autonomous", final.log)):
            s = RunLog.open(log).series("/joint_state")
            k = int(np.argmin(np.abs(s["t"] - 9.0)))
            qs.append((label, np.asarray(s["q"][k], dtype=float)))
        if render_snapshots("lwr4", load_scene(scene), qs, out_dir / "fig5_snapshots.png"):
            figs.append("fig5_snapshots.png")
        else:
            notes.append("offscreen rendering not available: no snapshot figure")
    except Exception as e:  # noqa: BLE001 - the snapshot is optional
        notes.append(f"snapshot skipped: {e}")
    notes.append(f"cpu {clock.elapsed:.1f} s")
    return Report(NAME, TITLE, PAPER, short, claims, tuple(figs), tuple(notes),
                  series={"clearance_before_m": c0, "clearance_final_m": cN,
                          "ee_error_max_m": ee_errors})
