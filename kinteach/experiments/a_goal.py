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
refinement splits the state acting at the touch (``kinteach.hmm.segments``): the motion before
the touch is unchanged to round-off and the correction's transition starts at the touch. The
primitive is learned on raw time with the smooth blend (eq. 1's responsibilities have no
compact support: see ``GENERATION_NOTE``).
Thresholds f_i = 5 N, f_s = 15 N (TTC's defaults). eta = 0.9: the forgetting factor that lets
three iterations get there (the residual shrinks about by (1 - eta) per iteration, down to
the spring's f_s / stiffness = 5 mm, where the hand no longer overrides T_ee).

Claims, each with its control (the mechanism off, which must fail the same criterion): the
generated goal's residual ||g - p_bar|| after three refinements and the autonomous run's final
position (control: eta = 0); the motion before the interaction (t < 3 s) unchanged, generated
and executed, and the correction starting at the touch (control: no correction window, every
state refined); no chatter in the taught runs (``kinteach.experiments.chatter``; control: the
same taught run with the anti-chatter rule switched off). ``short`` changes nothing (eight runs
of ~12 s, ~15 s CPU).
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
    no_chatter_claim,
    read_series,
    refine_step,
    require_ttc,
    run_logged,
    switching_note,
)
from kinteach.experiments.report import Report, claim, experiment_report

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
BLEND = "smooth"  # the compact blend: eq. 1's Gaussian responsibilities are never zero (notes)
ONSET_M = 0.001  # m: the correction has started once the motion departs by this much
ONSET_EARLY_S = 0.05  # s: the correction may not start earlier than this before the touch
ONSET_LATE_S = 0.5  # s: ... nor later than this after it (not at the next state boundary)
GENERATION_NOTE = (
    "settings: raw time (the paper's) and kinteach's smooth blend instead of eq. 1 as printed; "
    "generation: seed 000's duration method ([Saveriano2015] III-A, kinteach run --method "
    "duration) for the runs' reference and the claims; refine generates the old motion it "
    "mixes with the taught run by the continuous method (refine has no --method). Why the "
    "smooth blend: the refinement splits "
    "the state acting at the touch (kinteach.hmm.segments); with eq. 1's Gaussian "
    "responsibilities the new state's weight is never zero and is centred near the old one's "
    "mean, so the first refinement left the motion unchanged until 0.63 s after the touch and "
    "then moved it ~0.1 m within 0.3 s (measured, short setting); the compact blend starts the "
    "correction's transition at the touch"
)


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


def _chain(prim, demos, *, eta: float, window, out: Path, tag: str) -> list:
    """Refine ``prim`` with each of ``demos`` in turn; revisions saved as ``TAG.rI.json``."""
    prims = [prim]
    for i, demo in enumerate(demos, start=2):
        new, _ = refine_step(prims[-1], demo, eta=eta, window=window,
                             out_path=out / f"{tag}.r{i}.json")  # fmt: skip
        prims.append(new)
    return prims


def _before(g0, gN, t_end: float) -> float:
    """max ||g0(t) - gN(t)|| [m] over t < t_end on the common samples."""
    n = min(len(g0.t), len(gN.t))
    pre = g0.t[:n] < t_end
    return float(np.max(np.linalg.norm(g0.mean[:n][pre] - gN.mean[:n][pre], axis=1)))


def _onset(g0, gN, level: float = ONSET_M) -> float:
    """First time [s] the generated motion gN departs from g0 by more than ``level`` m."""
    n = min(len(g0.t), len(gN.t))
    corr = np.linalg.norm(gN.mean[:n] - g0.mean[:n], axis=1)  # (n,) m
    k = np.flatnonzero(corr > level)
    return float(g0.t[k[0]]) if k.size else float("inf")


def _run_change(a, b, t_end: float) -> float:
    m = min(len(a.t), len(b.t))
    pre = a.t[:m] < t_end
    return float(np.max(np.linalg.norm(a.pos["ee"][:m][pre] - b.pos["ee"][:m][pre], axis=1)))


def run(out_dir: Path, *, short: bool) -> Report:
    """Three teach-refine iterations and an autonomous run, and their controls (module
    docstring)."""
    from kinteach.experiments.chatter import RULE_OFF, switching
    from kinteach.experiments.figures_a import iterations_figure
    from kinteach.record import read_run_demo

    require_ttc(NAME)
    clock = CpuClock()
    p_bar = np.asarray(NEW_GOAL)
    prim, prim_path, _, _ = learn_pick(out_dir, blend=BLEND)
    prims = [prim]
    residuals = [float(np.linalg.norm(generated(prim).mean[-1] - p_bar))]
    runs, demos, sw, windows = [], [], [], []
    updated: list[tuple[int, ...]] = []
    for i in range(1, N_ITER + 1):
        offset = p_bar - generated(prims[-1]).mean[-1]  # (3,)
        script = out_dir / f"teach{i}.toml"
        script.write_text(guide_script(offset, i))
        r = run_logged(
            out_dir,
            f"teach{i}",
            primitive=out_dir / f"pick.r{i}.json",
            controller="ttc",
            teach_script=script,
        )
        s_i = read_series(r.log, frames=("ee",))
        runs.append((f"taught run {i} (pick.r{i})", s_i))
        sw.append(switching(r.summary, s_i))
        demos.append(read_run_demo(r.log))
        new, rep = refine_step(
            prims[-1], demos[-1], eta=ETA, window=WINDOW, out_path=out_dir / f"pick.r{i + 1}.json"
        )
        updated.append(rep.updated_states)
        windows.append(rep.window)
        prims.append(new)
        residuals.append(float(np.linalg.norm(generated(new).mean[-1] - p_bar)))
    final = run_logged(
        out_dir, "final", primitive=out_dir / f"pick.r{N_ITER + 1}.json", controller="ttc"
    )
    runs.append((f"autonomous (pick.r{N_ITER + 1})", read_series(final.log, frames=("ee",))))
    final_res = float(np.linalg.norm(np.asarray(final.summary["frames"]["ee"]["final"]) - p_bar))

    # controls. eta = 0: the teacher's runs would repeat taught run 1 (same primitive, same
    # offset), so its demo is reused; window off ("all"): the same taught runs refine every state
    c_eta = _chain(
        prim, [demos[0]] * N_ITER, eta=0.0, window=WINDOW, out=out_dir, tag="control_eta0"
    )
    c_win = _chain(prim, demos, eta=ETA, window="all", out=out_dir, tag="control_nowindow")
    c_res = float(np.linalg.norm(generated(c_eta[-1]).mean[-1] - p_bar))
    c_final = run_logged(
        out_dir, "control_eta0_final", primitive=out_dir / "control_eta0.r4.json", controller="ttc"
    )
    c_final_res = float(np.linalg.norm(
        np.asarray(c_final.summary["frames"]["ee"]["final"]) - p_bar))  # fmt: skip
    c_win_final = run_logged(
        out_dir,
        "control_nowindow_final",
        primitive=out_dir / "control_nowindow.r4.json",
        controller="ttc",
    )
    c_chat = run_logged(
        out_dir,
        "control_chatter_teach1",
        primitive=prim_path,
        controller="ttc",
        teach_script=out_dir / "teach1.toml",
        controller_options=RULE_OFF,
    )
    c_sw = switching(c_chat.summary, read_series(c_chat.log, frames=("ee",)))

    g0, gN = generated(prims[0], dt=0.001), generated(prims[-1], dt=0.001)  # the run's grid
    g_win = generated(c_win[-1], dt=0.001)
    changed = _before(g0, gN, T_TEACH_S)
    t_touch = float(windows[0][0]) if windows[0] else T_TEACH_S
    onset = _onset(g0, generated(prims[1], dt=0.001)) - t_touch
    c_onset = _onset(g0, generated(c_win[1], dt=0.001)) - t_touch
    # the correction pick.r1 -> pick.r4 over time: where it rises from 10 % to 90 % of its end
    n = min(len(g0.t), len(gN.t))
    corr = np.linalg.norm(gN.mean[:n] - g0.mean[:n], axis=1)  # (n,) m
    rise = [float(g0.t[np.argmax(corr >= a * corr[-1])]) for a in (0.1, 0.9)]
    s0, sN = runs[0][1], runs[-1][1]
    run_changed = _run_change(s0, sN, T_TEACH_S)
    c_run_changed = _run_change(s0, read_series(c_win_final.log, frames=("ee",)), T_TEACH_S)
    eta_off = "eta = 0 (no refinement), the same teacher; control_eta0.r4.json"
    win_off = "no correction window (--window all): every state refined; control_nowindow.r4"
    claims = (
        claim(
            "goal_residual_after_3",
            "generated goal of pick.r4 to p_bar (3 refinements)",
            "reaches p_bar after three demonstrations",
            residuals[-1],
            "m",
            below=RESIDUAL_M,
            control=(eta_off, c_res),
        ),
        claim(
            "autonomous_reaches_p_bar",
            "the autonomous run of pick.r4 ends at p_bar (final EE position to p_bar)",
            "reaches p_bar",
            final_res,
            "m",
            below=RESIDUAL_M,
            control=(eta_off + ", its autonomous run", c_final_res),
        ),
        claim(
            "before_interaction_unchanged",
            f"generated motion before {T_TEACH_S:g} s: largest change pick.r1 -> pick.r4",
            "first 3 s left unchanged",
            changed,
            "m",
            below=UNCHANGED_M,
            control=(win_off, _before(g0, g_win, T_TEACH_S)),
        ),
        claim(
            "before_interaction_run_unchanged",
            f"executed EE motion before {T_TEACH_S:g} s: taught run 1 vs autonomous run",
            "first 3 s left unchanged",
            run_changed,
            "m",
            below=UNCHANGED_M,
            control=(win_off + ", its autonomous run", c_run_changed),
        ),
        claim(
            "correction_starts_at_touch",
            f"the first refinement departs from pick.r1 (by > "
            f"{ONSET_M * 1e3:g} mm) at the touch: onset minus the window's start "
            f"({t_touch:.2f} s)",
            "correction from the touch on (III-B)",
            onset,
            "s",
            above=-ONSET_EARLY_S,
            below=ONSET_LATE_S,
            control=(win_off, c_onset),
        ),
        no_chatter_claim("the three taught runs", sw, c_sw, "taught run 1"),
    )
    fig = "fig3_goal.png"
    iterations_figure(
        runs,
        out_dir / fig,
        frame="ee",
        target=NEW_GOAL,
        mark_t=T_TEACH_S,
        title="EE x, y against time per iteration (dotted: p_bar)",
    )
    notes = (
        GENERATION_NOTE,
        f"p = {list(PICK_GOAL)} m, p_bar = {list(NEW_GOAL)} m, eta = {ETA}, window: the "
        "interaction mask; updated states per refinement: "
        + "; ".join(str(list(u)) for u in updated)
        + "; windows: "
        + "; ".join(f"{w[0]:.2f}-{w[1]:.2f} s" if w else "none" for w in windows),
        f"the first refinement departs from pick.r1 at {t_touch + onset:.3f} s (touch "
        f"{t_touch:.3f} s); the correction pick.r1 -> pick.r{N_ITER + 1} rises from 10 % to "
        f"90 % of its {corr[-1] * 1e3:.0f} mm between {rise[0]:.2f} s and {rise[1]:.2f} s",
        "generated goal residual per revision r1..r4: "
        + ", ".join(f"{v * 1e3:.1f} mm" for v in residuals),
        f"autonomous run final residual {final_res * 1e3:.1f} mm",
        switching_note(sw, c_sw),
        f"controls: eta = 0 leaves the goal {c_res * 1e3:.0f} mm off (autonomous "
        f"{c_final_res * 1e3:.0f} mm); without the window the motion before {T_TEACH_S:g} s "
        f"moves {_before(g0, g_win, T_TEACH_S) * 1e3:.1f} mm (executed "
        f"{c_run_changed * 1e3:.1f} mm)",
    )
    series = {
        "goal_residual_m": residuals,
        "final_residual_m": final_res,
        "switching": [[x.transitions, x.reversals] for x in sw],
    }
    return experiment_report(
        __name__, short, claims, (fig,), notes, cpu_s=clock.elapsed, series=series
    )
