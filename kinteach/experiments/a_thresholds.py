"""a-thresholds: a forearm push in a generic direction under TTC with f_s = 5, 15 and 30 N,
f_i = 5 N, with both readings of eq. 6 ([Saveriano2015] V-A.2 i-iii, Fig. 7).

Pipeline (the files in the folder), for FS in 5, 15, 30 and READING in along_force, full::

    kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json
    kinteach run --robot lwr4 --primitive pick.r1.json --controller ttc -o free.mcap
    kinteach run --robot lwr4 --primitive pick.r1.json --controller ttc --f-i 5 --f-s FS \\
        --interaction READING --teach-script push.toml -o fsFS_READING.mcap

The push (``push.toml``, written here): :data:`PUSH_N` N from 10.0 to 10.6 s at the middle of
the forearm (:data:`CONTACT_POINT`, half-way along link_4: where a hand would take it, not the
estimator's assumed contact at the link's end), in a *generic* direction:
:data:`GENERIC_ANGLE_DEG` off the forearm point's self-motion (``common.selfmotion_direction``)
toward world -z. Only the self-motion component can be followed without moving the EE; the
rest conflicts with T_ee (Fig. 7's point, which a push along the self-motion never shows: with
it the three runs were identical).

Fig. 7's statements, measured (the EE error is the EE's deviation from the free run while the
push acts; the *guidance effort* is the push divided by how far the contact point moves, here
read as its inverse: the elbow's displacement along the push per newton, larger is easier
guiding):

- f_s = f_i = 5 N puts T_ic first at once (the first transition goes to [T_ic, T_ee]);
- f_s = 30 N keeps T_ic in the null space of T_ee (no time in [T_ic, T_ee]);
- f_s = 15 N switches (time in [T_ic, T_ee] > 0);
- "the physical guidance is easier" with f_s = 5 N: its displacement per newton is larger than
  with f_s = 30 N (ratio > :data:`EASIER_FACTOR`);
- "if the tasks are in conflict, errors in the motion primitive execution are accumulated": with
  T_ic first (f_s = 5 N) the EE deviates > 3 mm; with f_s = 30 N (T_ee first) it stays < 3 mm.

Both readings of eq. 6 are run (``kinteach.control.ttc_controller``): ``full`` (3-D,
``J_C qdot = c f_e``) conflicts with T_ee for a generic push, and the claims above are read
on it; ``along_force`` (1-D along the push) gives 1 + 6 = 7 rows on the 7-DoF LWR, which meet
both tasks, so there f_s has no practical effect on the EE (the paper's "no practical effects
... if T_ic and T_ee are not in conflict"; claimed with ``full`` at f_s = 5 N as control).
Controls: the other thresholds (a threshold that never fires: f_s = 1000 N); for the guidance
ratio, the same ratio for the same push along the self-motion (the tasks do not conflict, so
swapping the priorities should not make guiding easier). No chatter claim here: no run
teaches (no refinement reads them) and the 25 N step crosses each threshold once.
``short``: runs of 12 s (the push ends at 10.6 s) instead of the primitive's duration +
settling.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
    PAPER_NOTE,
    CpuClock,
    deviation_from,
    joint_config_at,
    learn_pick,
    push_script,
    read_series,
    require_ttc,
    run_logged,
    selfmotion_direction,
)
from kinteach.experiments.report import Report, claim, experiment_report

NAME = "a-thresholds"
TITLE = "generic forearm push under TTC with f_s = 5, 15, 30 N (f_i = 5 N), both eq. 6 readings"
PAPER = "seed 000 V-A.2 i-iii, Fig. 7"

F_I = 5.0
F_S = (5.0, 15.0, 30.0)
F_NEVER = 1000.0  # N: a switching threshold that never fires (the controls)
READINGS = ("full", "along_force")
PUSH_N = 25.0  # N applied; read above f_s = 15 N (+ hysteresis) at the mid-forearm point
PUSH_S = (10.0, 10.6)  # s
CONTACT_POINT = (0.0, 0.0, 0.1)  # m in link_4 (elbow): the middle of the forearm
GENERIC_ANGLE_DEG = 45.0  # push direction: this far off the self-motion, toward world -z
EE_ERROR_M = 0.003  # "relatively small (less than 3 mm)"
EASIER_FACTOR = 1.2  # f_s = 5 N moves the contact point > 1.2x more per newton than 30 N
SHORT_DURATION_S = 12.0
T3 = "[T_ic, T_ee]"


def generic_direction(d: np.ndarray, angle_deg: float = GENERIC_ANGLE_DEG) -> np.ndarray:
    """(3,) unit push ``angle_deg`` off the self-motion direction ``d`` toward world -z."""
    down = np.array([0.0, 0.0, -1.0])
    u = down - (down @ d) * d
    u /= np.linalg.norm(u)
    a = math.radians(angle_deg)
    return math.cos(a) * d + math.sin(a) * u


def _point_displacement(s, s_free, d: np.ndarray) -> float:
    """Max displacement [m] of the elbow frame *along the push* ``d`` (3,) from the free run
    while the push acts: how far the teacher's push got the arm to go."""
    n = min(len(s.t), len(s_free.t))
    m = s.mask[:n]
    if not m.any():
        return 0.0
    return float(np.max((s.pos["elbow"][:n][m] - s_free.pos["elbow"][:n][m]) @ d))


def run(out_dir: Path, *, short: bool) -> Report:
    """A free run, then the push per f_s and reading, and the controls (module docstring)."""
    from kinteach.experiments.figures_a import weights_error_figure

    require_ttc(NAME)
    clock = CpuClock()
    _, prim_path, _, _ = learn_pick(out_dir)
    duration = SHORT_DURATION_S if short else None
    free = run_logged(out_dir, "free", primitive=prim_path, controller="ttc", duration=duration)
    s_free = read_series(free.log)
    t_mid = 0.5 * (PUSH_S[0] + PUSH_S[1])
    d_self, _ = selfmotion_direction(joint_config_at(free.log, t_mid), point=CONTACT_POINT)
    d = generic_direction(d_self)
    script = out_dir / "push.toml"
    script.write_text(push_script(
        "push the middle of the forearm in a generic direction (a-thresholds)",
        direction=d, magnitude=PUSH_N, start=PUSH_S[0], stop=PUSH_S[1], point=CONTACT_POINT,
        why=("[Saveriano2015] V-A.2, Fig. 7 (a-thresholds), written by the experiment: "
             f"{PUSH_N:g} N at the middle of link_4,\n{GENERIC_ANGLE_DEG:g} deg off the forearm "
             f"point's self-motion at {t_mid:g} s in free.mcap, toward -z\n(partly in "
             "conflict with the 6-D EE task)."),
    ))  # fmt: skip
    out: dict[tuple[float, str], dict] = {}
    series = []
    for reading in READINGS:
        for fs in (*F_S, F_NEVER):
            tag = f"fs{fs:g}_{reading}"
            r = run_logged(
                out_dir,
                tag,
                primitive=prim_path,
                controller="ttc",
                teach_script=script,
                duration=duration,
                controller_options={"f_i": F_I, "f_s": fs, "interaction": reading},
            )
            s = read_series(r.log)
            ttc = r.summary["ttc"]
            disp = _point_displacement(s, s_free, d)
            out[fs, reading] = {
                "transitions": ttc["transitions"],
                "time_in": ttc["time_in_definition_s"],
                "definitions": ttc["definitions"],
                "ee_deviation_m": deviation_from(s, s_free, "ee", s.mask),
                "displacement_per_n_m": disp / PUSH_N,
                "force_max_n": max((x.get("force_max_n", 0.0)
                                    for x in r.summary.get("interaction", [])), default=0.0),
            }  # fmt: skip
            if reading == "full" and fs != F_NEVER:
                series.append((f"f_s = {fs:g} N ({reading})", s))
    # the guidance ratio's control: the same push along the self-motion (no conflict with T_ee)
    along = out_dir / "control_selfmotion_push.toml"
    along.write_text(
        push_script(
            "the same push along the forearm point's self-motion (a-thresholds control)",
            direction=d_self,
            magnitude=PUSH_N,
            start=PUSH_S[0],
            stop=PUSH_S[1],
            point=CONTACT_POINT,
            why="a-thresholds: the guidance ratio's control (no conflict)",
        )
    )
    c_ease = {}
    for fs in (5.0, 30.0):
        r = run_logged(
            out_dir,
            f"control_selfmotion_fs{fs:g}",
            primitive=prim_path,
            controller="ttc",
            teach_script=along,
            duration=duration,
            controller_options={"f_i": F_I, "f_s": fs, "interaction": "full"},
        )
        c_ease[fs] = _point_displacement(read_series(r.log), s_free, d_self) / PUSH_N
    v = {k: out[k, "full"] for k in (*F_S, F_NEVER)}
    va = {k: out[k, "along_force"] for k in (*F_S, F_NEVER)}

    def first_to(x: dict) -> float:
        return float(bool(x["transitions"]) and x["transitions"][0]["to"] == T3)

    def t3(x: dict) -> float:
        return float(x["time_in"].get(T3, 0.0))

    def ease(a: dict, b: dict) -> float:
        return a["displacement_per_n_m"] / max(b["displacement_per_n_m"], 1e-12)

    never = f"f_s = {F_NEVER:g} N (the switch never fires)"
    claims = [
        claim(
            "fs5_direct_first_priority",
            "f_s = f_i = 5 N: the first transition goes to [T_ic, T_ee] (1 = yes)",
            "T_ic inserted directly as first priority (Fig. 7a)",
            first_to(v[5.0]),
            "",
            above=0.5,
            control=(never, first_to(v[F_NEVER])),
        ),
        claim(
            "fs30_nullspace_only",
            "f_s = 30 N: time spent in [T_ic, T_ee]",
            "T_ic always in the null space of T_ee (Fig. 7b)",
            t3(v[30.0]),
            "s",
            below=1e-9,
            control=("f_s = 5 N (T_ic first at once)", t3(v[5.0])),
        ),
        claim(
            "fs15_swaps",
            "f_s = 15 N: time spent in [T_ic, T_ee]",
            "transitions between T_ic and T_ee (Fig. 7c)",
            t3(v[15.0]),
            "s",
            above=0.0,
            control=(never, t3(v[F_NEVER])),
        ),
        claim(
            "fs5_guiding_easier",
            "f_s = 5 N vs 30 N: the contact point's displacement per newton, ratio",
            "physical guidance easier with f_s = f_i (V-A.2 i)",
            ease(v[5.0], v[30.0]),
            "",
            above=EASIER_FACTOR,
            control=(
                "no conflict: the same push along the self-motion, 5 vs 30 N",
                c_ease[5.0] / max(c_ease[30.0], 1e-12),
            ),
        ),
        claim(
            "fs5_conflict_ee_error",
            "f_s = 5 N, push in conflict with T_ee: EE deviation from the free run while pushed",
            "errors in the primitive's execution accumulate (V-A.2 i)",
            v[5.0]["ee_deviation_m"],
            "m",
            above=EE_ERROR_M,
            control=("f_s = 30 N (T_ee keeps the priority)", v[30.0]["ee_deviation_m"]),
        ),
        claim(
            "fs30_ee_kept",
            "f_s = 30 N: EE deviation from the free run while pushed",
            "T_ee executed, T_ic in its null space (V-A.2 ii)",
            v[30.0]["ee_deviation_m"],
            "m",
            below=EE_ERROR_M,
            control=("f_s = 5 N (T_ic first)", v[5.0]["ee_deviation_m"]),
        ),
        claim(
            "along_force_no_conflict",
            "eq. 6 along the force (1-D): the largest EE deviation over f_s = 5, 15, 30 N",
            "f_s has no practical effect when T_ic and T_ee do not conflict (V-A.2 iii)",
            max(va[k]["ee_deviation_m"] for k in F_S),
            "m",
            below=EE_ERROR_M,
            control=("eq. 6 in 3-D (the conflicting reading), f_s = 5 N", v[5.0]["ee_deviation_m"]),
        ),
    ]
    fig = "fig7_thresholds.png"
    weights_error_figure(series, out_dir / fig, definitions=v[15.0]["definitions"],
                         title="barycentric coordinates and EE error, f_s = 5, 15, 30 N (eq. 6 "
                         "in 3-D)")  # fmt: skip
    e_free = s_free.error("ee")
    notes = [
        PAPER_NOTE,
        "generation: seed 000's duration method on raw time ([Saveriano2015] III-A, eq. 1 as "
        "printed; kinteach run --method duration) for the runs' reference",
        f"push {PUSH_N:g} N at {list(CONTACT_POINT)} m in link_4, direction "
        f"{np.round(d, 4).tolist()} (self-motion {np.round(d_self, 4).tolist()}, "
        f"{GENERIC_ANGLE_DEG:g} deg off), {PUSH_S[0]:g}-{PUSH_S[1]:g} s",
        f"free run: EE tracking error max {np.nanmax(e_free) * 1e3:.2f} mm",
    ]
    for (fs, reading), x in out.items():
        notes.append(
            f"{reading}, f_s = {fs:g} N: transitions "
            + (", ".join(f"{y['t']:.2f} s -> {y['to']}" for y in x["transitions"]) or "none")
            + f"; EE deviation {x['ee_deviation_m'] * 1e3:.2f} mm; elbow displacement along "
            f"the push {x['displacement_per_n_m'] * 1e3:.2f} mm/N; interaction force max "
            f"{x['force_max_n']:.1f} N"
        )
    series = {f"{fs:g}/{rd}": x for (fs, rd), x in out.items()}
    return experiment_report(__name__, short, claims, (fig,), notes, cpu_s=clock.elapsed,
                             series=series)  # fmt: skip
