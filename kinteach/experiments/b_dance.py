"""b-dance: the retargeted dance refined kinesthetically in four taught runs ([Lee2011] VI,
Figs. 5-6).

Pipeline (the files in the folder; ``DIMS`` = :data:`DANCE_FRAMES`' dims)::

    kinteach learn demos/dance/observational.csv --states 10 --columns DIMS --frame r_hand \\
        --name dance -o dance.r1.json
    for i in 1 2 3 4:
      kinteach run --robot justin19 --primitive dance.r$i.json --controller tube \\
          --teach-script teach$i.toml --duration D -o teach$i.mcap --json > teach$i.json
      kinteach refine dance.r$i.json teach$i.mcap --eta 0.8 --dims DIMS_i -o dance.r$((i+1)).json
    kinteach run ... --primitive dance.r1.json -o untaught.mcap     # Fig. 5(a); r5: final.mcap

The observational demonstration is ``kinteach retarget``'s marker control of the synthetic
dancer (``demos/dance``): the dancer sweeps the right hand in front of the face, the retargeted
robot sweeps it about 0.16 m above its face (the seed's failure mode, Fig. 5(a)). Every frame
of [Lee2011] VI's selection is in the primitive (``frames.JUSTIN_FRAMES``: right and left hand
pose, elbows, torso orientation, chest pose, head orientation; 30 dims).

**Intended height** (what "the correct height" of Fig. 5(c) means here): the dancer's hand
height relative to its head marker, mapped onto the robot's head point of the marker mapping
(head_link_2 + [0.02, 0, 0.1] m, the head centre): ``z* = mean(z_head_robot) + mean(z_hand -
z_head)_dancer`` over the span in which the dancer's hand is at its face (``raise_profile`` =
1: 1.63-7.37 s), with ``z_head_robot`` by forward kinematics of the retargeted joints. One
number: the teacher corrects the height, not the sweep's shape.

**Teacher** (``teach$i.toml``, written here): a guiding hand ([[guide]], a spring of
:data:`GUIDE_STIFFNESS` N/m, at most :data:`GUIDE_MAX_N` N) on ``r_hand`` from
:data:`TEACH_START_S` to :data:`TEACH_STOP_S` s toward the primitive's reference shifted down by
what is still missing, ``offset = [0, 0, -(h_i - z*)]``, h_i the current primitive's mean
generated hand height over :data:`EVAL_SPAN_S`. Inside its tube the hand's potential pulls back
with its saturated ``Fmax`` = 30 N (Table II), so a :data:`GUIDE_MAX_N` N hand moves it within
the tube (the coaching area; ~2 cm past the border in the first run, inside it afterwards);
each refinement widens the corrected states' tube (the mix of old and new motion), so the next
pull goes further: [Lee2011] IV-D's "iteratively enlarge the size of the tube". (An earlier
teacher pulled with up to :data:`HARD_MAX_N` N, ~7-10 cm past the wall: the control of the
``teacher_inside_tube`` claim.) [Lee2011] VI's teacher also "rotat[ed] the torso, and
position[ed] the left hand away from its mobile base": in taught run :data:`TORSO_STEP` the
other hand pushes the torso's left side back (:data:`TORSO_PUSH_N` N at :data:`TORSO_POINT`,
7.5 N m about the yaw axis, above the torso's Fmax = 3 N m, so it turns to its tube's wall),
in taught run :data:`LEFT_STEP` it guides the left hand by :data:`LEFT_OFFSET`.

**Refinement**: ``refine`` with the run log (every frame's motion, ``read_run_demo(...,
primitive=P)``) and its interaction mask (the correction window, the hull of the samples in
which the teacher's force exceeded f_i = 5 N); forgetting factor ``eta`` = :data:`ETA` (the
weight of the taught run; with four steps and the hand following ~2/3 of each pull this leaves
under 3 cm; [Lee2011] does not give its value). States whose time support lies outside the
window keep their parameters exactly (docs/design.md 4.3).

Each refinement updates the dims of the frames corrected in its run only (``refine --dims``,
:func:`refined_dims`: ``r_hand``; ``r_hand,torso`` after run 2; ``r_hand,l_hand`` after run 3).

Claims, each with a control on the same taught runs (which must fail): (1) the generated hand
height reaches the intended height (residual of the mean height over :data:`EVAL_SPAN_S` < 3 cm;
control: eta = 0); the teacher keeps the hand within :data:`EXCESS_M` of its tube border
(control: the :data:`HARD_MAX_N` N hand, taught run 1 again); the first refinement widens the
hand's tube by :data:`ENLARGE_FACTOR` (control: the same refinement from a run without the
teacher); the torso turns by > :data:`TORSO_MIN_RAD` and the left hand moves by
> :data:`LEFT_SHARE` of the teacher's offset (control of both: ``--dims r_hand`` in every step,
the correction not selected); (2) frames outside ``--dims`` keep
their motion (within :data:`UNCHANGED_M`) and (3) their tubes (no radius falls by more than
:data:`TUBE_KEEP_TOL`; control of both: no ``--dims``); (4) outside the union of the
correction windows (by :data:`WINDOW_MARGIN_S`) no dim's tube radius falls by more than
:data:`TUBE_TOL` (control: ``--window all``). Fig. 6: the hand height per revision; Fig. 5:
snapshots (rows: r1 without a teacher, taught run 1, r5 without a teacher). ``short`` changes
nothing: the shipped dance is 9 s, seven runs cost ~7 x (IK + 9 s at the tube loop's rate).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from kinteach.experiments.common import (
    PAPER_NOTE,
    CpuClock,
    paper_settings,
    refine_step,
    shipped,
    write_summary,
)
from kinteach.experiments.dance_measures import (
    WINDOW_MARGIN_S,
    frame_changes,
    hand_excess,
    hand_radius,
    mean_height,
    span_shift,
    windows_outside,
)
from kinteach.experiments.dance_teacher import (
    EVAL_SPAN_S,
    GUIDE_MAX_N,
    GUIDE_STIFFNESS,
    HAND,
    HARD_MAX_N,
    LEFT_OFFSET,
    LEFT_STEP,
    REFINED,
    ROBOT,
    TEACH_START_S,
    TEACH_STOP_S,
    TORSO_POINT,
    TORSO_PUSH,
    TORSO_PUSH_N,
    TORSO_STEP,
    dance_frames,
    guide_script,
    intended_height,
    refined_dims,
)
from kinteach.experiments.report import Report, claim, experiment_report
from kinteach.experiments.snapshots import snapshot_figure

NAME = "b-dance"
TITLE = (
    "retargeted dance refined in four taught runs: right hand down to face height, torso "
    "turned, left hand moved (tube)"
)
PAPER = "seed 001 VI, Figs. 5-6"

N_STATES = 10  # [Lee2011] VI: "ten states and one Gaussian model for each state"
N_STEPS = 4  # [Lee2011] VI: "four kinesthetic demonstrations"
ETA = 0.8  # forgetting factor (weight of each taught run); see the module docstring
EXCESS_M = 0.03  # m: the teacher keeps the hand within 3 cm of its tube border
ENLARGE_FACTOR = 1.2  # the first refinement widens the hand's tube in the span >= 1.2x
RESIDUAL_M = 0.03  # m, the target for the hand-height residual
TUBE_TOL = 0.01  # tube radius (m or rad per dim) may fall this much outside the windows
BLEND = "smooth"  # compact blend (the notes: why)
TORSO_MIN_RAD = 0.02  # rad: the refined torso turns at least this much over the span
LEFT_SHARE = 0.25  # the refined left hand moves at least this share of the teacher's offset
SNAPSHOT_CAMERA = {
    "azimuth": 200.0,
    "elevation": -15.0,
    "distance": 2.8,
    "lookat": (0.5, 0.0, 1.25),
}  # deg, deg, m, m: the whole upper body
SNAPSHOT_ROWS_S = (2.0, 5.0)  # s, Fig. 5's times: (a) r1 untaught, (b) taught run 1, (c) r5
UNCHANGED_M = 0.02  # m or rad: frames outside --dims keep their motion within 2 cm (notes)
TUBE_KEEP_TOL = 0.05  # m or rad: untouched dims' tube radii may fall this much (notes)


def run_tube(
    out_dir: Path, name: str, primitive: Any, teach_script: Path | None, duration: float
) -> tuple[Path, dict]:
    """``kinteach run --robot justin19 --controller tube ... -o NAME.mcap --json > NAME.json``."""
    from kinteach.api import simulate_run

    log_path = out_dir / f"{name}.mcap"
    result = simulate_run(ROBOT, primitive, controller="tube", duration=duration,
                          teach_script=teach_script, log=log_path)  # fmt: skip
    summary = dict(result.summary)
    write_summary(out_dir / f"{name}.json", summary)
    return log_path, summary


def run(out_dir: Path, *, short: bool) -> Report:
    """Learn, then four teach-refine steps (see the module docstring)."""
    from kinteach.demo.readers import read_demo
    from kinteach.experiments.figures_b import dance_heights_figure
    from kinteach.hmm import generate
    from kinteach.primitive import save_primitive
    from kinteach.primitive.frames import frame_dims
    from kinteach.primitive.ops import learn_primitive
    from kinteach.record import read_run_demo

    clock = CpuClock()
    obs_path = shipped("demos", "dance/observational.csv")
    markers_path = shipped("demos", "dance/markers.csv")
    dims = frame_dims(dance_frames())
    obs = read_demo(obs_path, columns=dims)
    duration = float(obs.t[-1] - obs.t[0])
    z_star = intended_height(obs_path, markers_path, duration)
    prim, _ = learn_primitive(
        [obs], n_states=N_STATES, frame=HAND, name="dance", **paper_settings(BLEND)
    )
    save_primitive(prim, out_dir / "dance.r1.json", force=True)
    prims, trajs = [prim], [generate(prim.model)]
    training = [(obs.t - obs.t[0], obs.data[:, dims.index(f"{HAND}.z")])]
    heights = [mean_height(prim, trajs[0])]
    windows, pulls, inside = [], [], []
    demos = []
    for i in range(1, N_STEPS + 1):
        dz = heights[-1] - z_star
        pulls.append(dz)
        script = out_dir / f"teach{i}.toml"
        script.write_text(guide_script(dz, i))
        gen_s = float(trajs[-1].t[-1])
        log, summary = run_tube(out_dir, f"teach{i}", out_dir / f"dance.r{i}.json", script, gen_s)
        inside.append(((summary.get("tube") or {}).get(HAND) or {}).get("inside_share"))
        demo = read_run_demo(log, primitive=prims[-1])
        demos.append(demo)
        new, rep = refine_step(
            prims[-1],
            demo,
            eta=ETA,
            dims=refined_dims(i),
            out_path=out_dir / f"dance.r{i + 1}.json",
        )
        windows.append(tuple(rep.window) if rep.window else (0.0, gen_s))
        training.append((demo.t - demo.t[0], demo.data[:, prim.dims.index(f"{HAND}.z")]))
        prims.append(new)
        trajs.append(generate(new.model))
        heights.append(mean_height(new, trajs[-1]))
    residuals = [abs(h - z_star) for h in heights]

    # controls, on the same taught runs: eta = 0; every dim refined (no --dims); every state
    # refined (--window all); the right hand's dims only (the torso and left-hand corrections
    # not selected)
    def chain(tag: str, dims: Any = refined_dims, **kw: Any) -> tuple[Any, Any]:
        p = prim
        for i, demo in enumerate(demos, start=1):
            p = refine_step(p, demo, out_path=out_dir / f"{tag}.r{i + 1}.json",
                            dims=dims(i) if dims else None, **kw)[0]  # fmt: skip
        return p, generate(p.model)

    c_eta, g_eta = chain("control_eta0", eta=0.0)
    c_dims, g_dims = chain("control_alldims", dims=None, eta=ETA)
    c_win, g_win = chain("control_nowindow", eta=ETA, window="all")
    c_hand, g_hand = chain("control_handonly", dims=lambda i: REFINED, eta=ETA)
    c_residual = abs(mean_height(c_eta, g_eta) - z_star)
    # the teacher inside the tube: run 1 again with a hand that pulls past the wall
    hard = out_dir / "control_hard_teach1.toml"
    hard.write_text(guide_script(pulls[0], 1, HARD_MAX_N))
    hard_log, _ = run_tube(
        out_dir, "control_hard_teach1", out_dir / "dance.r1.json", hard, float(trajs[0].t[-1])
    )
    excess = max(hand_excess(out_dir / f"teach{i}.mcap") for i in range(1, N_STEPS + 1))
    c_excess = hand_excess(hard_log)
    # the tube widens because the teacher moved the hand: the same first refinement (window,
    # eta, dims) from a run of r1 without the teacher (Fig. 5(a)'s run)
    untaught_log, _ = run_tube(
        out_dir, "untaught", out_dir / "dance.r1.json", None, float(trajs[0].t[-1])
    )
    c_new1, _ = refine_step(prim, read_run_demo(untaught_log, primitive=prim), eta=ETA,
                            dims=REFINED, window=windows[0],
                            out_path=out_dir / "control_untaught.r2.json")  # fmt: skip
    r1_radius = hand_radius(prims[0], trajs[0])
    enlarge = hand_radius(prims[1], trajs[1]) / r1_radius
    c_enlarge = hand_radius(c_new1, generate(c_new1.model)) / r1_radius
    final_log, _ = run_tube(
        out_dir, "final", out_dir / f"dance.r{N_STEPS + 1}.json", None, float(trajs[-1].t[-1])
    )
    g0, gN = trajs[0], trajs[-1]
    changes = frame_changes(prims[0], g0, prims[-1], gN)
    c_changes = frame_changes(prims[0], g0, c_dims, g_dims)
    corrected = sorted({f for i in range(1, N_STEPS + 1) for f in refined_dims(i)})
    untouched_frames = [f for f in changes if f not in corrected]
    untouched_dims = [k for k, d in enumerate(prim.dims) if d.split(".")[0] not in corrected]
    torso_turn = span_shift(prim, g0, gN, "torso", "r")
    c_torso_turn = span_shift(prim, g0, g_hand, "torso", "r")
    off_norm = float(np.linalg.norm(LEFT_OFFSET))
    left_share = span_shift(prim, g0, gN, "l_hand", "t", LEFT_OFFSET) / off_norm
    c_left_share = span_shift(prim, g0, g_hand, "l_hand", "t", LEFT_OFFSET) / off_norm

    def shrink_outside(g: Any) -> float:
        n = min(len(g0.t), len(g.t))
        out = windows_outside(g0.t[:n], windows)
        d = g0.tube[:n][out] - g.tube[:n][out]
        return float(d.max()) if d.size else 0.0

    def shrink_untouched(g: Any) -> float:
        n = min(len(g0.t), len(g.t))
        return float((g0.tube[:n, untouched_dims] - g.tube[:n, untouched_dims]).max())

    worst_change = max(changes[f] for f in untouched_frames)
    c_worst_change = max(c_changes[f] for f in untouched_frames)
    off_dims = "no --dims: every dim of the corrected states refined (control_alldims.r5)"
    hand_only = "--dims r_hand in every step: the correction not selected (control_handonly.r5)"
    claims = (
        claim(
            "hand_height_residual",
            f"mean generated right-hand height over {EVAL_SPAN_S} s "
            f"after {N_STEPS} refinements to the intended (face) height z* = {z_star:.3f} m",
            "moving approximately in the correct height (target < 3 cm)",
            residuals[-1],
            "m",
            below=RESIDUAL_M,
            control=("eta = 0 (no refinement) on the same taught runs", c_residual),
        ),
        claim(
            "teacher_inside_tube",
            "largest excess of the right hand over its tube radius "
            f"in the taught runs (a {GUIDE_MAX_N:g} N hand)",
            "the teacher moves the robot inside the tube (coaching area, IV-D)",
            excess,
            "m",
            below=EXCESS_M,
            control=(f"a {HARD_MAX_N:g} N hand pulling past the wall, taught run 1", c_excess),
        ),
        claim(
            "tube_enlarged",
            "the first refinement widens the right hand's tube: mean "
            f"radius over {EVAL_SPAN_S} s, r2 / r1",
            "iteratively enlarge the size of the tube (IV-D)",
            enlarge,
            "",
            above=ENLARGE_FACTOR,
            control=(
                "no teacher: the same refinement from a run of r1 without the hand",
                c_enlarge,
            ),
        ),
        claim(
            "torso_turned",
            f"the torso turned by the teacher in taught run {TORSO_STEP}: "
            f"mean generated torso rotation change r1 -> r5 over {EVAL_SPAN_S} s",
            "the teacher refined the torso's rotation (VI)",
            torso_turn,
            "rad",
            above=TORSO_MIN_RAD,
            control=(hand_only, c_torso_turn),
        ),
        claim(
            "left_hand_moved",
            f"the left hand moved by the teacher in taught run "
            f"{LEFT_STEP}: mean generated change r1 -> r5 over {EVAL_SPAN_S} s along the "
            f"teacher's offset, share of its {off_norm * 100:.1f} cm",
            "the left hand positioned away from the mobile base (VI)",
            left_share,
            "",
            above=LEFT_SHARE,
            control=(hand_only, c_left_share),
        ),
        claim(
            "untouched_frames_unchanged",
            "largest change r1 -> r5 of the generated motion of "
            f"any frame other than {', '.join(corrected)} (m, or rad for orientation-only "
            "frames)",
            "only newly corrected motion elements are updated (IV-D)",
            worst_change,
            "m|rad",
            below=UNCHANGED_M,
            control=(off_dims, c_worst_change),
        ),
        claim(
            "untouched_tubes_kept",
            "largest decrease r1 -> r5 of any untouched dim's tube radius, anywhere",
            "tube size not decreased for unnecessary parts (IV-D)",
            shrink_untouched(gN),
            "m|rad",
            below=TUBE_KEEP_TOL,
            control=(off_dims, shrink_untouched(g_dims)),
        ),
        claim(
            "tube_not_shrunk_outside",
            "largest decrease of any dim's tube radius r1 -> r5 "
            f"more than {WINDOW_MARGIN_S:g} s outside the correction windows",
            "tube size not decreased for unnecessary parts (IV-D)",
            shrink_outside(gN),
            "m|rad",
            below=TUBE_TOL,
            control=(
                "no correction window (--window all): control_nowindow.r5",
                shrink_outside(g_win),
            ),
        ),
    )
    fig = "fig6_hand_height.png"
    dance_heights_figure(
        trajs,
        [p.dims.index(f"{HAND}.z") for p in prims],
        training,
        out_dir / fig,
        intended=z_star,
        windows=windows,
    )
    figs = [fig]
    snap_note = ""
    try:  # Fig. 5: (a) r1 without a teacher, (b) taught run 1, (c) r5 (kinteach.render)
        snapshot_figure((untaught_log, out_dir / "teach1.mcap", final_log), SNAPSHOT_ROWS_S,
                        out_dir / "fig5_snapshots.png", stack="rows",
                        camera=SNAPSHOT_CAMERA)  # fmt: skip
        figs.append("fig5_snapshots.png")
        snap_note = (
            "fig5_snapshots.png, rows as Fig. 5: (a) dance.r1 without a teacher, (b) "
            "taught run 1, (c) dance.r5 without a teacher, each at "
            f"{list(SNAPSHOT_ROWS_S)} s"
        )
    except Exception as e:
        snap_note = f"snapshots skipped: {type(e).__name__}: {e}"
    notes = (
        PAPER_NOTE,
        "settings: raw time (the paper's), kinteach's smooth blend instead of eq. 1; generation: "
        "the continuous method ([Lee2011] IV-B, the paper's) for the runs and the claims",
        "why the tolerances of the --dims claims (measured, short setting): a refinement splits "
        "the state acting at the touch (kinteach.hmm.segments); the kept dims keep their old "
        "lines in every refit state, but the split moves where the blend passes from one state's "
        "line to the next, so kept dims still change by ~1 cm (r_elbow 1.05 cm, head 1.06 cm) and "
        "their tubes by ~2 cm; with eq. 1 as printed, whose responsibilities reach every instant, "
        "2.1 cm and 4.5 cm. Without --dims (the control): 14.5 cm and 15.6 cm",
        f"intended height z* = {z_star:.4f} m (robot head centre + the dancer's hand-to-head "
        f"offset, mean over the raised span); eta = {ETA}; refined dims (--dims) per step: "
        + "; ".join(",".join(refined_dims(i)) for i in range(1, N_STEPS + 1))
        + f"; guide {GUIDE_STIFFNESS:g} N/m, <= {GUIDE_MAX_N:g} N, "
        f"{TEACH_START_S:g}-{TEACH_STOP_S:g} s; torso: {TORSO_PUSH_N:g} N at "
        f"{list(TORSO_POINT)} m of torso_link_3 along {list(TORSO_PUSH)} in run {TORSO_STEP}; "
        f"left hand: a guide by {list(LEFT_OFFSET)} m in run {LEFT_STEP}",
        f"torso rotation change r1 -> r5 over the span {torso_turn:.4f} rad (control "
        f"{c_torso_turn:.4f}); left hand along the offset {left_share * off_norm * 100:.1f} cm "
        f"(control {c_left_share * off_norm * 100:.1f} cm); the first refinement's hand tube "
        f"ratio {enlarge:.3f}, from the untaught run {c_enlarge:.3f}",
        "mean hand height per revision r1..r5: " + ", ".join(f"{h:.4f} m" for h in heights),
        "residual per revision r1..r5: " + ", ".join(f"{r * 100:.1f} cm" for r in residuals),
        "teacher's pull per step: " + ", ".join(f"{d * 100:.1f} cm" for d in pulls),
        "correction windows: " + ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in windows),
        "largest generated change r1 -> r5 per frame (m; rad for orientation-only frames): "
        + ", ".join(f"{f} {v:.4f}" for f, v in changes.items()),
        "the same without --dims (control): "
        + ", ".join(f"{f} {v:.4f}" for f, v in c_changes.items()),
        f"share of time r_hand in its tube per taught run: {inside}",
        snap_note,
        "mean r_hand tube radius over the span per revision r1..r5: "
        + ", ".join(f"{hand_radius(p, g) * 100:.1f} cm" for p, g in zip(prims, trajs, strict=True)),
    )
    cpu_s = clock.elapsed
    series = {
        "hand_height_m": heights,
        "residual_m": residuals,
        "intended_height_m": z_star,
        "pull_m": pulls,
        "windows_s": [list(w) for w in windows],
        "frame_change": changes,
        "cpu_s": cpu_s,
    }
    return experiment_report(__name__, short, claims, figs, notes, cpu_s=cpu_s, series=series)
