"""b-tube: the refinement tube under a deterministic 55 N push at the right elbow, tubes from
the learned variance ([Lee2011] VI, second experiment, Fig. 7, eq. 4, Table II).

Pipeline (the files in the folder): a "hold" primitive over the frames of Fig. 7 (torso
orientation, right elbow position, right hand pose) learned from :data:`HOLD_DEMOS` FK demos
of justin19 holding slightly different postures near home (``hold.r1.json``): each demo is
the home posture plus a constant offset per joint (:data:`ARM_SPREAD_RAD` on the arm and head
joints, :data:`TORSO_SPREAD_RAD` on the torso's) and a little joint noise. Its tube radii are
eq. 4's, ``delta(t) = 3 sqrt(trace Sigma(t)) + eps`` per frame component
(``kinteach.sim.multiframe``): nothing is set by hand. Three tube runs with
``teach/b_tube_elbow_push.toml`` (55 N in -y at the right elbow, a 1 Hz 2nd-order filter
step at 0.5 s, held)::

    kinteach run --robot justin19 --primitive hold.r1.json --controller tube \\
        --teach-script teach/b_tube_elbow_push.toml --duration 5 -o with_tube.mcap
    ... --controller-config: tube = "torso=,inf"                        -> without_torso_tube
    ... tube = "torso=,inf;r_elbow=inf;r_hand=inf,inf"                   -> control_no_tubes

Table II gains throughout; the left arm under joint PD (Fig. 7 and Table II name only the
torso and the right arm), the neck position-controlled as in VI. The damping floor is
:data:`OMEGA_FLOOR` rad/s (the controller's default 5 rad/s lets the frames yield at a pace
where the free torso turns ~0.02 rad in 5 s, 5x below the paper's Fig. 7; at 1 rad/s it turns
~0.16 rad, the paper's scale).

**What the tubes do here** (measured, the notes give this run's numbers). Inside its tube a
frame's potential saturates at ``Fmax`` (30 N for the elbow), less than the push, so the elbow
yields until its soft wall (``kl`` = 1500 N/m) takes the push, at its radius (2-5 cm over
time); the torso, whose tube (eq. 4's ``eps_r`` = 0.05 rad plus its small learned spread) is
not reached, stays within a few mrad. With no tubes (every ``delta = inf``) only the saturated
potentials hold the robot: the elbow goes ~0.19 m and the torso turns ~0.17 rad in 4 s (Fig.
7's magnitudes: torso ~0.05-0.1 rad, hand ~0.2 m). Without the torso tube alone nothing changes
(the elbow's wall carries the push before the torso reaches its border): the paper's
dashed-line comparison needs a torso tube that the push reaches, which these learned radii do
not give; it is reported, not claimed.

Claims, each with its control (which must fail): the elbow is held by its tube (its largest
excess over its radius is below one wall depth, the depth at which the wall alone adds
:data:`WALL_FMAX` Fmax: ``acosh(e^2) Fmax / kl``, :func:`wall_depth`); the torso stays inside
its tube (control of both: the run with no tubes); the tubes cut the elbow's deviation (ratio
without / with tubes; control: the same ratio with the elbow's tube widened to 1 m, its wall
out of the push's reach, the other tubes kept). The hand is not pushed; its deviations
against its radii are reported.
Setting: full 5 s per run, short 4 s (four runs). Same claims.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kinteach.experiments.common import PAPER_NOTE, CpuClock
from kinteach.experiments.report import Report, claim, experiment_report

NAME = "b-tube"
TITLE = "refinement tube (radii from the learned variance) under a 55 N push at the right elbow"
PAPER = "seed 001 VI, Fig. 7, eq. 4, Table II"

ROBOT = "justin19"
FRAMES = {"torso": "orientation", "r_elbow": "position", "r_hand": "pose"}
JOINT_PD_FRAMES = ("l_elbow", "l_hand")  # the left arm: joint PD, not a tube frame
FULL_S, SHORT_S = 5.0, 4.0  # sim time per run, s
OMEGA_FLOOR = 1.0  # rad/s, the tube controller's damping floor (module docstring)
WALL_FMAX = 2.0  # the margin past a radius: where the soft wall alone adds 2 Fmax
WALL_DEPTH_U = math.acosh(math.exp(WALL_FMAX))  # ln cosh(u) = 2 at u = 2.69
CUT_FACTOR = 2.0  # the tubes cut the elbow's largest deviation at least 2x
HOLD_DEMOS = 5
ARM_SPREAD_RAD = 0.03  # per-demo posture offset (std) of the arm and head joints
TORSO_SPREAD_RAD = 0.005  # ... and of the torso joints
HOLD_NOISE_RAD = 1e-3  # joint noise within a demo
TEACH = "b_tube_elbow_push.toml"
WIDE_M = 1.0  # m: an elbow tube whose wall the push never reaches (the cut ratio's control)
COMPONENTS = (  # (label, frame, "t" | "r", unit)
    ("torso orientation", "torso", "r", "rad"),
    ("elbow position", "r_elbow", "t", "m"),
    ("hand position", "r_hand", "t", "m"),
    ("hand orientation", "r_hand", "r", "rad"),
)
RUNS = {  # run name -> tube radius overrides (None: eq. 4's radii)
    "with_tube": None,
    "without_torso_tube": "torso=,inf",
    "control_no_tubes": "torso=,inf;r_elbow=inf;r_hand=inf,inf",
    "control_wide_elbow_tube": f"r_elbow={WIDE_M!r}",
}
PAPER_SCALE = {"torso orientation": "~0.05-0.1 rad", "hand position": "~0.2 m"}


def wall_depth(frame: str, component: str) -> float:
    """Depth past the radius at which the soft wall alone adds ``WALL_FMAX * Fmax`` ([Lee2011]
    eq. 8 as read in :mod:`kinteach.control.stiffness`): ``acosh(e^2) Fmax / kl`` (m or rad)."""
    from kinteach.control.tube_controller import default_gains

    _k0, kl, F = default_gains(frame, component)
    return WALL_DEPTH_U * F / kl


def controller_options(tube: str | None) -> dict:
    """Controller options of one run (the TOML ``--controller-config`` holds the same)."""
    out: dict = {"frames": {f: {"kind": "none"} for f in JOINT_PD_FRAMES},
                 "omega_floor": OMEGA_FLOOR}  # fmt: skip
    if tube:
        out["tube"] = tube
    return out


def hold_primitive(out_dir: Path):
    """Learn the hold primitive over :data:`FRAMES` and save it as ``hold.r1.json``."""
    from kinteach.hmm import learn
    from kinteach.primitive import Primitive, save_primitive
    from kinteach.primitive.frames import frames_demo_from_joints
    from kinteach.robot import load_robot

    robot = load_robot(ROBOT)
    rng = np.random.default_rng(0)
    torso = np.array([n.startswith("torso") for n in robot.joint_names])  # (nq,)
    spread = np.where(torso, TORSO_SPREAD_RAD, ARM_SPREAD_RAD)  # (nq,)
    seqs = []
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)  # s
    for _ in range(HOLD_DEMOS):
        q = robot.home + spread * rng.standard_normal(robot.nq)  # (nq,) this demo's posture
        Q = np.tile(q, (t.size, 1)) + HOLD_NOISE_RAD * rng.standard_normal((t.size, robot.nq))
        d = frames_demo_from_joints(robot, t, Q, FRAMES)
        seqs.append((d.t, d.data))
    model, _ = learn(seqs, 2, rng=np.random.default_rng(0), blend="eq1")  # as the paper
    prim = Primitive(model, d.columns, frame="r_hand", name="hold",
                     provenance={"experiment": NAME, "demos": HOLD_DEMOS,
                                 "arm_spread_rad": ARM_SPREAD_RAD,
                                 "torso_spread_rad": TORSO_SPREAD_RAD,
                                 "noise_rad": HOLD_NOISE_RAD})  # fmt: skip
    path = out_dir / "hold.r1.json"
    save_primitive(prim, path, force=True)
    return path


def _run(out_dir: Path, name: str, prim_path: Path, duration: float, tube: str | None) -> dict:
    """One logged tube run; returns its summary and its ``/tube`` series per frame."""
    from kinteach.api import simulate_run
    from kinteach.record import RunLog
    from kinteach.resources import data_dir

    log_path = out_dir / f"{name}.mcap"
    result = simulate_run(ROBOT, str(prim_path), controller="tube", duration=duration,
                          teach_script=str(data_dir("teach") / TEACH), log=log_path,
                          controller_options=controller_options(tube))  # fmt: skip
    log = RunLog.open(log_path)
    series = {f: log.series("/tube", frame=f) for f in FRAMES}
    return {"summary": dict(result.summary), "series": series}


def _curve(series: dict, frame: str, comp: str, what: str = "deviation") -> tuple:
    s = series[frame]
    return s["t"], np.asarray(s[f"{what}_{comp}"], dtype=float)


def run(out_dir: Path, *, short: bool) -> Report:
    """Four runs (eq. 4's tubes, without the torso tube, without tubes, the elbow's tube out of
    reach), claims and Fig. 7."""
    from kinteach.experiments.figures_b import tube_errors_figure

    clock = CpuClock()
    out_dir = Path(out_dir)
    duration = SHORT_S if short else FULL_S
    prim_path = hold_primitive(out_dir)
    runs = {name: _run(out_dir, name, prim_path, duration, tube) for name, tube in RUNS.items()}
    on = runs["with_tube"]["series"]
    stats = {}  # (run, label) -> (max deviation, max excess over the with-tube radius)
    radius = {}
    for label, frame, comp, _u in COMPONENTS:
        t_r, r = _curve(on, frame, comp, "radius")
        radius[label] = (t_r, r)
        for rname, rr in runs.items():
            t, d = _curve(rr["series"], frame, comp)
            r_at = np.interp(t, t_r, r)  # (T,) the with-tube radius at the same times
            stats[rname, label] = (float(np.nanmax(d)), float(np.nanmax(d - r_at)))
    depth_e = wall_depth("r_elbow", "t")
    off = "no tubes (every delta = inf): control_no_tubes"
    e_on, e_off = stats["with_tube", "elbow position"], stats["control_no_tubes", "elbow position"]
    e_wide = stats["control_wide_elbow_tube", "elbow position"]
    t_on, t_off = stats["with_tube", "torso orientation"], stats[
        "control_no_tubes", "torso orientation"]  # fmt: skip
    claims = (
        claim(
            "elbow_held_by_tube",
            "the elbow's largest excess over its eq. 4 radius: below "
            f"one wall depth ({depth_e:.3g} m)",
            "deviations kept near the tube borders (Fig. 7)",
            e_on[1],
            "m",
            below=depth_e,
            control=(off, e_off[1]),
        ),
        claim(
            "torso_inside_tube",
            "the torso orientation's largest excess over its eq. 4 radius (negative: inside)",
            "the tube disables refinement beyond its radius (VI)",
            t_on[1],
            "rad",
            below=0.0,
            control=(off, t_off[1]),
        ),
        claim(
            "tubes_cut_elbow_deviation",
            f"the elbow's largest deviation without tubes / with them (> {CUT_FACTOR:g})",
            "tube size as a tool to enable/disable refinement (VI)",
            e_off[0] / max(e_on[0], 1e-12),
            "",
            above=CUT_FACTOR,
            control=(
                f"the elbow's wall out of reach (its radius {WIDE_M:g} m, the other "
                "tubes eq. 4's): no tubes / control_wide_elbow_tube",
                e_off[0] / max(e_wide[0], 1e-12),
            ),
        ),
    )
    fig = "fig7_tube_errors.png"
    curves = {rname: {label: _curve(r["series"], frame, comp)
                      for label, frame, comp, _u in COMPONENTS}
              for rname, r in runs.items()}  # fmt: skip
    tube_errors_figure(curves["with_tube"], curves["control_no_tubes"], radius, out_dir / fig,
                       units={label: u for label, _f, _c, u in COMPONENTS},
                       without_label="without tubes")  # fmt: skip
    rtf = {rname: r["summary"].get("realtime_factor") for rname, r in runs.items()}
    notes = [
        PAPER_NOTE,
        "generation: the continuous method ([Lee2011] IV-B) of a 2-state hold primitive; the "
        f"tube radii are eq. 4's from its learned variance (eps_t 0.01 m, eps_r 0.05 rad); "
        f"damping floor {OMEGA_FLOOR:g} rad/s",
    ]
    for label, _f, _c, unit in COMPONENTS:
        r = radius[label][1]
        notes.append(
            f"{label}: radius {np.nanmin(r):.4g}-{np.nanmax(r):.4g} {unit}; largest deviation "
            + ", ".join(f"{rn} {stats[rn, label][0]:.4g}" for rn in RUNS)
            + f" {unit}"
            + (f" (paper, Fig. 7: {PAPER_SCALE[label]})" if label in PAPER_SCALE else "")
        )
    notes += [
        "without the torso tube alone the torso's largest deviation is "
        f"{stats['without_torso_tube', 'torso orientation'][0]:.4g} rad against "
        f"{t_on[0]:.4g} rad with it: the elbow's wall carries the push before the torso meets "
        "its border, so the paper's dashed-line comparison is not reproduced with these "
        "learned radii (module docstring)",
        f"real-time factor of the runs (wall): {rtf}; CPU of the experiment {clock.elapsed:.1f} s",
    ]
    series = {rname: {label: {"t": c[0].tolist(), "deviation": c[1].tolist()}
                      for label, c in cs.items()} for rname, cs in curves.items()}  # fmt: skip
    series = {"radius": {k: [float(np.nanmin(v[1])), float(np.nanmax(v[1]))]
                         for k, v in radius.items()},
              "max_deviation": {f"{a}/{b}": v[0] for (a, b), v in stats.items()},
              "curves": series}  # fmt: skip
    return experiment_report(__name__, short, claims, (fig,), notes, series=series)
