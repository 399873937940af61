"""b-tube: the refinement tube under a deterministic 55 N push at the right elbow
([Lee2011] VI, second experiment, Fig. 7, Table II).

Pipeline (the files in the folder): a "hold" primitive over the frames of Fig. 7 (torso
orientation, right elbow position, right hand pose) learned from three FK demos of justin19
standing at home (``hold.r1.json``); two tube runs with ``teach/b_tube_elbow_push.toml`` (55 N
in -y at the right elbow, a 1 Hz 2nd-order filter step at 0.5 s, held: the force of
``teach/elbow_55N_step.toml`` without its release at 4 s, because in the coaching area the
robot yields at the speed the damping floor allows)::

    kinteach run --robot justin19 --primitive hold.r1.json --controller tube \\
        --controller-config with_tube.toml --teach-script teach/b_tube_elbow_push.toml \\
        --duration 5 -o with_tube.mcap      # and without_tube.toml: torso delta_r = inf

Table II gains throughout. The left arm is under joint PD (its frames are not tube frames:
Fig. 7 and Table II name only the torso and the right arm; the neck is position-controlled as
in VI). The radii are chosen by hand, as the paper's were ("selected manually for this
comparison"): the torso's small, the arm's just above what the push makes of them once the
torso's wall holds, so every frame ends near its border and the arm's walls do not carry the
push (the torso's tube decides):

==========================  ==========  =================================================
frame component             radius      why
==========================  ==========  =================================================
torso orientation           0.005 rad   the tube under test (the free torso: 0.018 at 5 s)
right elbow position        0.12 m      the elbow reaches 0.115 m by 5 s with the torso tube
right hand position         0.025 m     the hand 0.023 m
right hand orientation      0.03 rad    the hand 0.027 rad
==========================  ==========  =================================================

**Mechanism.** The elbow and hand potentials are world-frame potentials whose Jacobians
include the torso joints. Inside their tubes their tanh parts are saturated: each pulls back
with about ``Fmax`` = 30 N whatever the deviation (the coaching area), less than the 55 N
push, so the push moves the arm and the torso until some wall takes it. With the torso tube,
the torso's soft wall (``kl`` = 1600 Nm/rad) stops the torso 1.5 mrad past 0.005 rad while
the arm stays inside its tubes (their walls carry nothing). Without it (``delta_r = inf``)
only the torso's 3 Nm tanh holds the torso, which keeps turning (0.018 rad at 5 s, ~3x).

**What else yields.** Fig. 7's frames (Table II) leave one torso motion free: tilting
``q2`` up and ``q3`` down by the same angle keeps the torso link's orientation (it depends on
``q2 + q3``) and the chest level (``q4 = -(q2 + q3)``) but moves the shoulders. The push
drives it at the damping floor's pace (``q2`` +28 deg, ``q3`` -28 deg after 5 s, in both
runs); most of the elbow's 0.12 m comes from it. ``q3`` reaches its lower limit (0 deg) at
~5.4 s, which is why the runs stop at 5 s. A chest position potential (seed 001 VI lists the
chest pose among the captured components) would hold it, but with a third 30 N tanh the
push is balanced inside every tube and no wall is reached (measured: torso 0.008 rad, elbow
0.033 m, with or without the torso tube), so it is left out, as in Table II.

**Claims and margins.** "Near the border" is read as: the largest deviation of each of the
four components lies between :data:`NEAR_BORDER` times its radius and its radius plus one wall
depth, the depth at which the soft wall alone pushes back with :data:`WALL_FMAX` = 2 more
``Fmax`` (``f_l(delta + u) = 2 Fmax`` -> ``u = acosh(e^2) Fmax / kl``; torso 5.0 mrad, elbow
and hand 54 mm, hand orientation 81 mrad; :func:`wall_depth`). Measured, the torso's
overshoot past its wall is 1.5 mrad. "The torso deviates more without the
tube": the ratio of the torso's largest deviations without and with it exceeds
:data:`MORE_FACTOR`.

Setting: full 5 s per run, short 4 s (Fig. 7's window; the torso ratio is then ~2.2 instead
of ~2.8, the arm's deviations 0.83-0.88 of their radii instead of 0.9-0.96). Same claims.
The damping is the controller's default (zeta 0.7, floor 5 rad/s); a lower floor lets the
frames move faster but overshoot their walls.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kinteach.experiments.common import PAPER_NOTE, CpuClock
from kinteach.experiments.report import Report, claim

NAME = "b-tube"
TITLE = "refinement tube under a 55 N push at the right elbow, with and without the torso tube"
PAPER = "seed 001 VI, Fig. 7, Table II"

ROBOT = "justin19"
FRAMES = {"torso": "orientation", "r_elbow": "position", "r_hand": "pose"}
# manual radii (module docstring): frame -> (delta_t [m] | None, delta_r [rad] | None)
RADII: dict[str, tuple[float | None, float | None]] = {
    "torso": (None, 0.005),
    "r_elbow": (0.12, None),
    "r_hand": (0.025, 0.03),
}
JOINT_PD_FRAMES = ("l_elbow", "l_hand")  # the left arm: joint PD, not a tube frame
FULL_S, SHORT_S = 5.0, 4.0  # sim time per run, s (q3 meets its limit at ~5.4 s)
NEAR_BORDER = 0.8  # a component "reaches its border": max deviation >= 0.8 radius
MORE_FACTOR = 1.5  # without the torso tube the torso deviates > 1.5x more
WALL_FMAX = 2.0  # the margin past a radius: where the soft wall alone adds 2 Fmax
WALL_DEPTH_U = math.acosh(math.exp(WALL_FMAX))  # ln cosh(u) = 2 at u = 2.69
HOLD_DEMOS = 3
HOLD_NOISE_RAD = 1e-3  # joint noise of the hold demos (a primitive needs some spread)
TEACH = "b_tube_elbow_push.toml"
COMPONENTS = (  # (label, frame, "t" | "r", unit)
    ("torso orientation", "torso", "r", "rad"),
    ("elbow position", "r_elbow", "t", "m"),
    ("hand position", "r_hand", "t", "m"),
    ("hand orientation", "r_hand", "r", "rad"),
)


def wall_depth(frame: str, component: str) -> float:
    """Depth past the radius at which the soft wall alone adds ``WALL_FMAX * Fmax`` ([Lee2011]
    eq. 8 as read in :mod:`kinteach.control.stiffness`): ``acosh(e^2) Fmax / kl`` (m or rad)."""
    from kinteach.control.tube_controller import default_gains

    _k0, kl, F = default_gains(frame, component)
    return WALL_DEPTH_U * F / kl


def tube_option(with_torso_tube: bool, with_arm_tubes: bool = True) -> str:
    """The ``tube`` controller option (``FRAME=DELTA_T[,DELTA_R]`` entries) of one run."""
    parts = []
    for frame, (dt_, dr_) in RADII.items():
        if frame == "torso" and not with_torso_tube:
            dr_ = math.inf
        if frame != "torso" and not with_arm_tubes:
            dt_ = None if dt_ is None else math.inf
            dr_ = None if dr_ is None else math.inf
        parts.append(f"{frame}={'' if dt_ is None else dt_:}" + ("" if dr_ is None else f",{dr_}"))
    return ";".join(parts)


def controller_options(with_torso_tube: bool, with_arm_tubes: bool = True) -> dict:
    """Controller options of one run (the TOML ``--controller-config`` holds the same)."""
    return {"tube": tube_option(with_torso_tube, with_arm_tubes),
            "frames": {f: {"kind": "none"} for f in JOINT_PD_FRAMES}}  # fmt: skip


def hold_primitive(out_dir: Path):  # noqa: ANN201
    """Learn the hold primitive over :data:`FRAMES` and save it as ``hold.r1.json``."""
    from kinteach.hmm import learn
    from kinteach.primitive import Primitive, save_primitive
    from kinteach.primitive.frames import frames_demo_from_joints
    from kinteach.robot import load_robot

    robot = load_robot(ROBOT)
    rng = np.random.default_rng(0)
    seqs = []
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)  # s
    for _ in range(HOLD_DEMOS):
        Q = np.tile(robot.home, (t.size, 1)) + HOLD_NOISE_RAD * rng.standard_normal(
            (t.size, robot.nq)
        )
        d = frames_demo_from_joints(robot, t, Q, FRAMES)
        seqs.append((d.t, d.data))
    model, _ = learn(seqs, 2, rng=np.random.default_rng(0), blend="eq1")  # as the paper
    prim = Primitive(model, d.columns, frame="r_hand", name="hold",
                     provenance={"experiment": NAME, "demos": HOLD_DEMOS,
                                 "noise_rad": HOLD_NOISE_RAD})  # fmt: skip
    path = out_dir / "hold.r1.json"
    save_primitive(prim, path, force=True)
    return path


def _run(out_dir: Path, name: str, prim_path: Path, duration: float, with_tube: bool,
         with_arm_tubes: bool = True) -> dict:
    """One logged tube run; returns its summary and its ``/tube`` series per frame."""
    from kinteach.record import RunLog, RunLogWriter
    from kinteach.resources import data_dir
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    config = RunConfig(ROBOT, str(prim_path), controller="tube", duration=duration,
                       teach_script=str(data_dir("teach") / TEACH),
                       controller_options=controller_options(with_tube, with_arm_tubes))
    setup = prepare(config)
    log_path = out_dir / f"{name}.mcap"
    with RunLogWriter(log_path, force=True, metadata=setup.metadata,
                      urdf_text=setup.robot.urdf_text) as log:  # fmt: skip
        result = simulate(setup, log)
    log = RunLog.open(log_path)
    series = {f: log.series("/tube", frame=f) for f in FRAMES}
    return {"summary": dict(result.summary), "series": series}


def _curve(series: dict, frame: str, comp: str) -> tuple[np.ndarray, np.ndarray]:
    s = series[frame]
    return s["t"], s["deviation_t" if comp == "t" else "deviation_r"]


def run(out_dir: Path, *, short: bool) -> Report:
    """Two runs (with and without the torso tube), the claims and Fig. 7."""
    from kinteach.experiments.figures_b import tube_errors_figure

    clock = CpuClock()
    out_dir = Path(out_dir)
    duration = SHORT_S if short else FULL_S
    prim_path = hold_primitive(out_dir)
    runs = {
        "with_tube": _run(out_dir, "with_tube", prim_path, duration, True),
        "without_tube": _run(out_dir, "without_tube", prim_path, duration, False),
        "no_tubes": _run(out_dir, "control_no_tubes", prim_path, duration, False, False),
    }
    dev = {}  # (run, label) -> max deviation
    for rname, r in runs.items():
        for label, frame, comp, _u in COMPONENTS:
            dev[rname, label] = float(np.nanmax(_curve(r["series"], frame, comp)[1]))

    claims = []
    ratios, depths = [], []
    for label, frame, comp, unit in COMPONENTS:
        radius = RADII[frame][0 if comp == "t" else 1]
        depth = wall_depth(frame, comp)
        d = dev["with_tube", label]
        ratios.append(d / radius)
        depths.append((d - radius) / depth)
        claims.append(claim(
            f"{frame}_{'position' if comp == 't' else 'orientation'}_near_border",
            f"with the tubes the {label} deviation ends near its border: at least "
            f"{NEAR_BORDER:g} x its {radius:g} {unit} radius and at most one wall depth "
            f"({depth:.3g} {unit}) beyond it",
            "deviations keep close to the tube borders (Fig. 7)", d, unit,
            above=NEAR_BORDER * radius, below=radius + depth,
            control=("no tubes (every delta = inf)", dev["no_tubes", label])))  # fmt: skip
    torso_with = dev["with_tube", "torso orientation"]
    torso_without = dev["without_tube", "torso orientation"]
    claims.append(claim(
        "torso_deviates_more_without_tube",
        f"without the torso tube (delta = inf) the torso deviates more: ratio of the largest "
        f"torso deviations without / with (> {MORE_FACTOR:g})",
        "dashed torso curve above the solid one (Fig. 7)", torso_without / torso_with, "",
        above=MORE_FACTOR,
        control=("the torso tube off in both runs (without / without)", 1.0)))  # fmt: skip
    claims.append(
        claim(
            "torso_without_tube_leaves_the_tube",
            "without the torso tube the torso goes past the 0.005 rad radius by more than one "
            "wall depth (the tube, not the tanh, stopped it)",
            "the tube disables refinement of the torso beyond its radius",
            torso_without - (RADII["torso"][1] + wall_depth("torso", "r")),
            "rad",
            above=0.0,
            control=("with the torso tube", torso_with - (RADII["torso"][1]
                                                          + wall_depth("torso", "r"))),
        )
    )

    fig = "fig7_tube_errors.png"
    curves = {rname: {label: _curve(r["series"], frame, comp)
                      for label, frame, comp, _u in COMPONENTS}
              for rname, r in runs.items()}  # fmt: skip
    radii = {label: RADII[frame][0 if comp == "t" else 1] for label, frame, comp, _u in COMPONENTS}
    tube_errors_figure(curves["with_tube"], curves["without_tube"], radii, out_dir / fig,
                       units={label: u for label, _f, _c, u in COMPONENTS})  # fmt: skip
    rtf = {rname: r["summary"].get("realtime_factor") for rname, r in runs.items()}
    notes = (
        PAPER_NOTE,
        "Radii chosen by hand, as the paper's were: torso 0.005 rad, elbow 0.12 m, hand "
        "0.025 m and 0.03 rad; Table II gains; left arm under joint PD, neck under position "
        "control; the 55 N push is held (teach/b_tube_elbow_push.toml).",
        "Mechanism: inside their tubes the elbow and hand potentials (world frame, Jacobians "
        "over the torso joints) pull back with their saturated Fmax = 30 N each, less than "
        "the push, so arm and torso yield until a wall takes it. With the torso tube the "
        f"torso's wall stops it at {torso_with:.4f} rad and the arm settles inside its tubes; "
        f"without it only the torso's 3 Nm tanh holds the torso, which turns to "
        f"{torso_without:.4f} rad, carrying the arm until the elbow meets its own wall.",
        "Scale: the paper's torso error reaches ~0.05-0.1 rad and its hand ~0.2 m; here the "
        "free torso turns ~0.02 rad in 5 s, the elbow moves ~0.12 m (mostly the torso's "
        "tilt/counter-tilt null motion, which Table II's frames leave free: q2 +28 deg, q3 "
        "-28 deg, until q3's limit at ~5.4 s) and the hand 0.023 m.",
        "Largest deviation / radius per component with the tubes: "
        + ", ".join(f"{lab} {r:.2f}" for (lab, *_), r in zip(COMPONENTS, ratios, strict=True))
        + "; (deviation - radius) / wall depth: "
        + ", ".join(f"{d:.2f}" for d in depths)
        + ".",
        f"Real-time factor of the runs (wall): {rtf}; CPU of the experiment {clock.elapsed:.1f} s.",
    )
    series = {rname: {label: {"t": c[0].tolist(), "deviation": c[1].tolist()}
                      for label, c in cs.items()} for rname, cs in curves.items()}  # fmt: skip
    return Report(NAME, TITLE, PAPER, short, tuple(claims), (fig,), notes,
                  {"radii": radii, "max_deviation": {f"{a}/{b}": v for (a, b), v in dev.items()},
                   "curves": series})  # fmt: skip
