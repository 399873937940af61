"""a-goal: the goal moves from p to p_bar through three taught runs and refinements under TTC
([Saveriano2015] V-A.1, Fig. 3).

Pipeline (the files in the folder), for i = 1, 2, 3::

    kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json
    kinteach run --robot lwr4 --primitive pick.r$i.json --controller ttc \\
        --teach-script teach$i.toml -o teach$i.mcap --demo-out teach$i.csv --json > teach$i.json
    kinteach refine pick.r$i.json teach$i.mcap --eta 0.9 -o pick.r$((i+1)).json
    kinteach run --robot lwr4 --primitive pick.r4.json --controller ttc -o final.mcap

The teacher (``teach$i.toml``, written here): from 3 s on a guiding hand (a spring of
3000 N/m, 40 N at most) pulls the end effector toward the primitive's reference displaced by
``p_bar - g_i``, g_i the current primitive's generated goal: the teacher shifts the rest of the
motion so that it ends at p_bar, and holds until the run ends, so the interaction mask (the
refinement's correction window, ``--window`` auto) covers the goal state. A fixed-target hand
(``teach/a_goal_guide.toml``) drags the end effector to p_bar within ~1.5 s instead, and the
refinement's EM then aligns the long stay at p_bar with a middle state (see the report notes).
Correction window: the run log's interaction mask (``--window`` auto, from ~3.07 s). The
refinement updates only the states whose generated responsibility lies inside it
(``kinteach.hmm.incremental``: states 4-7 of 7; the three that own 0-4.94 s stay frozen, the
third because it takes over at 3.07 s, as the teacher starts), so the motion before the
interaction is unchanged; the earlier rule (temporal 2-sigma overlap) updated that state and
moved the motion before 3 s by 10-21 mm, which a hand-set ``--window 4:1000`` had worked around.
The price: the refined motion switches from the old motion to the new one at the end of the
frozen state that straddles the window's start (~4.9-5.1 s, the whole correction within ~0.2 s;
in the notes).
Thresholds f_i = 5 N, f_s = 15 N (TTC's defaults). eta = 0.9: the forgetting factor that lets
three iterations get there (the residual shrinks about by (1 - eta) per iteration, down to
the spring's f_s / stiffness = 5 mm, where the hand no longer overrides T_ee).

Claims: the generated goal's residual ||g - p_bar|| after three refinements, the autonomous
run's final position, and the motion before the interaction (t < 3 s) unchanged: the largest
difference between the generated trajectories of pick.r1 and pick.r4 before 3 s.
``short`` changes nothing (four runs of ~12 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
    NEW_GOAL,
    PICK_GOAL,
    CpuClock,
    generated,
    learn_pick,
    read_series,
    refine_step,
    require_ttc,
    run_logged,
)
from kinteach.experiments.report import Report, claim

NAME = "a-goal"
TITLE = "goal refined from p to p_bar in three taught runs (TTC, f_i/f_s = 5/15 N)"
PAPER = "seed 000 V-A.1, Fig. 3"

ETA = 0.9
N_ITER = 3
T_TEACH_S = 3.0  # the teacher starts at 3 s ([Saveriano2015] V-A.1)
GUIDE_STIFFNESS = 3000.0  # N/m
RESIDUAL_M = 0.010  # target residual after three iterations
UNCHANGED_M = 0.001  # motion before the interaction unchanged
WINDOW = "auto"  # refine --window from the run log's interaction mask; module docstring


def guide_script(offset: np.ndarray, i: int) -> str:
    """The i-th teacher: a guide on ``ee`` from 3 s to the end, toward ref + ``offset`` (m)."""
    o = ", ".join(repr(float(v)) for v in offset)
    return (
        f'name = "a-goal teacher {i}: shift the motion after 3 s to end at p_bar"\n\n'
        "[[guide]]\n"
        'frame = "ee"\n'
        f"start = {T_TEACH_S}                    # s; no stop: held until the run ends\n"
        f"offset = [{o}]   # m, p_bar - current generated goal\n"
        f"stiffness = {GUIDE_STIFFNESS}             # N/m\n"
        "damping = 60.0                 # N s/m\n"
        "max_force = 40.0               # N\n"
        "ramp = 0.3                     # s\n"
    )


def run(out_dir: Path, *, short: bool) -> Report:
    """Three teach-refine iterations and an autonomous run (see the module docstring)."""
    from kinteach.experiments.figures_a import iterations_figure
    from kinteach.record import read_run_demo

    require_ttc(NAME)
    clock = CpuClock()
    p_bar = np.asarray(NEW_GOAL)
    prim, prim_path, _, _ = learn_pick(out_dir)
    prims = [prim]
    residuals = [float(np.linalg.norm(generated(prim).mean[-1] - p_bar))]
    runs = []
    updated: list[tuple[int, ...]] = []
    for i in range(1, N_ITER + 1):
        offset = p_bar - generated(prims[-1]).mean[-1]  # (3,)
        script = out_dir / f"teach{i}.toml"
        script.write_text(guide_script(offset, i))
        r = run_logged(out_dir, f"teach{i}", primitive=out_dir / f"pick.r{i}.json",
                       controller="ttc", teach_script=script)
        runs.append((f"taught run {i} (pick.r{i})", read_series(r.log, frames=("ee",))))
        new, rep = refine_step(prims[-1], read_run_demo(r.log), eta=ETA, window=WINDOW,
                               out_path=out_dir / f"pick.r{i + 1}.json")
        updated.append(rep.updated_states)
        prims.append(new)
        residuals.append(float(np.linalg.norm(generated(new).mean[-1] - p_bar)))
    final = run_logged(out_dir, "final", primitive=out_dir / f"pick.r{N_ITER + 1}.json",
                       controller="ttc")
    runs.append((f"autonomous (pick.r{N_ITER + 1})", read_series(final.log, frames=("ee",))))
    final_res = float(np.linalg.norm(np.asarray(final.summary["frames"]["ee"]["final"]) - p_bar))

    g0, gN = generated(prims[0], dt=0.001), generated(prims[-1], dt=0.001)  # the run's grid
    n = min(len(g0.t), len(gN.t))
    before = g0.t[:n] < T_TEACH_S
    changed = float(np.max(np.linalg.norm(g0.mean[:n][before] - gN.mean[:n][before], axis=1)))
    # the correction pick.r1 -> pick.r4 over time: where it rises from 10 % to 90 % of its end
    corr = np.linalg.norm(gN.mean[:n] - g0.mean[:n], axis=1)  # (n,) m
    rise = [float(g0.t[np.argmax(corr >= a * corr[-1])]) for a in (0.1, 0.9)]
    s0, sN = runs[0][1], runs[-1][1]
    m = min(len(s0.t), len(sN.t))
    pre = s0.t[:m] < T_TEACH_S
    run_changed = float(np.max(np.linalg.norm(s0.pos["ee"][:m][pre] - sN.pos["ee"][:m][pre],
                                              axis=1)))
    claims = (
        claim("goal_residual_after_3", "generated goal of pick.r4 to p_bar (3 refinements)",
              "reaches p_bar after three demonstrations", residuals[-1], "m", below=RESIDUAL_M),
        claim("autonomous_reaches_p_bar", "the autonomous run of pick.r4 ends at p_bar "
              "(final EE position to p_bar)", "reaches p_bar", final_res, "m", below=RESIDUAL_M),
        claim("before_interaction_unchanged", f"generated motion before {T_TEACH_S:g} s: "
              "largest change pick.r1 -> pick.r4", "first 3 s left unchanged", changed, "m",
              below=UNCHANGED_M),
        claim("before_interaction_run_unchanged", f"executed EE motion before {T_TEACH_S:g} s: "
              "taught run 1 vs autonomous run", "first 3 s left unchanged", run_changed, "m",
              below=UNCHANGED_M),
    )
    fig = "fig3_goal.png"
    iterations_figure(runs, out_dir / fig, frame="ee", target=NEW_GOAL, mark_t=T_TEACH_S,
                      title="EE x, y against time per iteration (dotted: p_bar)")
    notes = (
        f"p = {list(PICK_GOAL)} m, p_bar = {list(NEW_GOAL)} m, eta = {ETA}, window: the "
        "interaction mask; updated states per refinement: "
        + "; ".join(str(list(u)) for u in updated),
        f"the correction pick.r1 -> pick.r{N_ITER + 1} rises from 10 % to 90 % of its "
        f"{corr[-1] * 1e3:.0f} mm between {rise[0]:.2f} s and {rise[1]:.2f} s (the end of the "
        "frozen state that straddles the window's start; the run reference smooths it over "
        "~0.1 s)",
        "generated goal residual per revision r1..r4: "
        + ", ".join(f"{v * 1e3:.1f} mm" for v in residuals),
        f"autonomous run final residual {final_res * 1e3:.1f} mm",
        f"cpu {clock.elapsed:.1f} s",
    )
    return Report(NAME, TITLE, PAPER, short, claims, (fig,), notes,
                  series={"goal_residual_m": residuals, "final_residual_m": final_res})
