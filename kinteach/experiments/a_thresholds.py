"""a-thresholds: the same forearm push under TTC with f_s = 5, 30 and 15 N, f_i = 5 N
([Saveriano2015] V-A.2 i-iii, Fig. 7).

Pipeline (the files in the folder), for FS in 5, 30, 15::

    kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json
    kinteach run --robot lwr4 --primitive pick.r1.json --controller ttc -o free.mcap
    kinteach run --robot lwr4 --primitive pick.r1.json --controller ttc --f-i 5 --f-s FS \\
        --teach-script push.toml -o fs$FS.mcap --json > fs$FS.json

The push (``push.toml``, written here): 20 N from 10.0 s to 10.6 s at the end of link_4 (the
forearm; where the estimator's contact model puts the touch, so it reads 20 N: see
``common.FOREARM_POINT``), along the self-motion direction of that point at the push's middle
time in the free run (``common.selfmotion_direction``: the elbow-point Jacobian times the
null-space basis of the 6-D EE Jacobian). Such a push is compatible with the EE task ("T_ee and
T_ic are not in conflict", V-A.2 i): the teacher swings the elbow about the shoulder-wrist axis.
20 N crosses f_s = 15 N (+ the rule's 1 N hysteresis) but not 30 N.

TTC runs with its default interaction reading, ``along_force`` (``n^T xdot_C = c ||f_e||``,
``kinteach.control.ttc_controller``): ``[T_ic, T_ee]`` is then 1 + 6 = 7 rows on the 7-DoF LWR
and both tasks are met, so the three runs move the same (the measured EE and elbow deviations
agree to 0.01 mm). The 3-D reading (``--interaction full``: the forearm point also held still
across the push) conflicts with T_ee as soon as the elbow has swung off the push's fixed world
direction: 13-15 mm EE deviation with T_ic first (f_s = 5 and 15 N), 0.95 mm below T_ee.

Claims (each run's TTC summary and log): f_s = f_i = 5 N inserts T_ic directly as the first
priority (the first transition goes to [T_ic, T_ee]); f_s = 30 N keeps T_ic in the null space
of T_ee (no time in [T_ic, T_ee]); f_s = 15 N switches (>= 2 transitions, some time in
[T_ic, T_ee]); for every f_s the push moves the forearm (the elbow's deviation from the free
run) while the EE error caused by the push stays < 3 mm ("the value of f_s has no practical
effects on the system if T_ic and T_ee are not in conflict"). The EE error caused by the push
is the EE's deviation from the free run over the interaction (the free run's own tracking
error, 0.1 mm at most on the smoothed reference, is reported, not counted). ``short``: runs of
12 s (the push ends at 10.6 s) instead of the primitive's duration + the settling time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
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
from kinteach.experiments.report import Report, claim

NAME = "a-thresholds"
TITLE = "forearm push under TTC with f_s = 5, 30, 15 N (f_i = 5 N)"
PAPER = "seed 000 V-A.2 i-iii, Fig. 7"

F_I = 5.0
F_S = (5.0, 30.0, 15.0)
PUSH_N = 20.0  # between f_s = 15 N (+ 1 N hysteresis) and 30 N
PUSH_S = (10.0, 10.6)  # s
EE_ERROR_M = 0.003  # "relatively small (less than 3 mm)"
MOVED_M = 0.02  # the push moves the forearm's elbow frame at least this far from the free run
SHORT_DURATION_S = 12.0
T3 = "[T_ic, T_ee]"


def run(out_dir: Path, *, short: bool) -> Report:
    """A free run, then three runs of the same push, one per f_s (see the module docstring)."""
    from kinteach.experiments.figures_a import weights_error_figure

    require_ttc(NAME)
    clock = CpuClock()
    _, prim_path, _, _ = learn_pick(out_dir)
    duration = SHORT_DURATION_S if short else None
    free = run_logged(out_dir, "free", primitive=prim_path, controller="ttc", duration=duration)
    s_free = read_series(free.log)
    t_mid = 0.5 * (PUSH_S[0] + PUSH_S[1])
    d, _ = selfmotion_direction(joint_config_at(free.log, t_mid))
    script = out_dir / "push.toml"
    script.write_text(push_script(
        "push the forearm along the elbow's self-motion (a-thresholds)",
        direction=d, magnitude=PUSH_N, start=PUSH_S[0], stop=PUSH_S[1],
        why=("[Saveriano2015] V-A.2, Fig. 7 (a-thresholds), written by the experiment: 20 N at "
             "the end of link_4\n(the estimator's contact point, so it reads 20 N) along the "
             f"forearm point's self-motion direction at {t_mid:g} s\nin free.mcap (compatible "
             "with the 6-D EE task to first order)."),
    ))  # fmt: skip
    out: dict[float, dict] = {}
    series = []
    for fs in F_S:
        r = run_logged(out_dir, f"fs{fs:g}", primitive=prim_path, controller="ttc",
                       teach_script=script, duration=duration,
                       controller_options={"f_i": F_I, "f_s": fs})
        s = read_series(r.log)
        ttc = r.summary["ttc"]
        e = s.error("ee")
        out[fs] = {
            "transitions": ttc["transitions"],
            "time_in": ttc["time_in_definition_s"],
            "definitions": ttc["definitions"],
            "ee_error_max_m": float(np.nanmax(e)),
            "ee_error_interaction_m": float(np.nanmax(e[s.mask])) if s.mask.any() else 0.0,
            "ee_deviation_m": deviation_from(s, s_free, "ee", s.mask),
            "elbow_deviation_m": deviation_from(s, s_free, "elbow", s.mask),
        }
        series.append((f"f_i = {F_I:g} N, f_s = {fs:g} N", s))
    first = out[5.0]["transitions"][0]["to"] if out[5.0]["transitions"] else ""
    claims = [
        claim("fs5_direct_first_priority", "f_s = f_i = 5 N: the first transition goes to "
              "[T_ic, T_ee] (1 = yes)", "T_ic inserted directly as first priority (Fig. 7a)",
              float(first == T3), "", above=0.5),
        claim("fs30_nullspace_only", "f_s = 30 N: time spent in [T_ic, T_ee]",
              "T_ic always in the null space of T_ee (Fig. 7b)", out[30.0]["time_in"].get(T3, 0.0),
              "s", below=1e-9),
        claim("fs15_transitions", "f_s = 15 N: number of transitions",
              "transitions between T_ic and T_ee (Fig. 7c)", float(len(out[15.0]["transitions"])),
              "", above=1.5),
        claim("fs15_swaps", "f_s = 15 N: time spent in [T_ic, T_ee]", "priority swapped",
              out[15.0]["time_in"].get(T3, 0.0), "s", above=0.0),
    ]
    for fs in F_S:
        v = out[fs]
        claims += [
            claim(f"fs{fs:g}_forearm_moved", f"f_s = {fs:g} N: the push moves the elbow (max "
                  "deviation from the free run)", "physical guidance accomplished",
                  v["elbow_deviation_m"], "m", above=MOVED_M),
            claim(f"fs{fs:g}_ee_error", f"f_s = {fs:g} N: EE error caused by the push (max "
                  "deviation from the free run during the interaction)",
                  "< 3 mm: f_s has no practical effect when the tasks do not conflict",
                  v["ee_deviation_m"], "m", below=EE_ERROR_M),
        ]
    fig = "fig7_thresholds.png"
    weights_error_figure(series, out_dir / fig, definitions=out[15.0]["definitions"],
                         title="barycentric coordinates and EE error for f_s = 5, 30, 15 N")
    e_free = s_free.error("ee")
    notes = (
        f"push direction {np.round(d, 4).tolist()} (world), {PUSH_N:g} N, "
        f"{PUSH_S[0]:g}-{PUSH_S[1]:g} s",
        f"free run: EE tracking error max {np.nanmax(e_free) * 1e3:.1f} mm, RMS "
        f"{np.sqrt(np.nanmean(e_free**2)) * 1e3:.2f} mm (the same in every run)",
    ) + tuple(
        f"f_s = {fs:g} N: transitions "
        + ", ".join(f"{x['t']:.2f} s -> {x['to']}" for x in v["transitions"])
        + f"; EE deviation from the free run {v['ee_deviation_m'] * 1e3:.2f} mm, elbow "
        f"{v['elbow_deviation_m'] * 1e3:.0f} mm; EE tracking error during the push "
        f"{v['ee_error_interaction_m'] * 1e3:.1f} mm"
        for fs, v in out.items()
    ) + (f"cpu {clock.elapsed:.1f} s",)
    return Report(NAME, TITLE, PAPER, short, tuple(claims), (fig,), notes,
                  series={f"{fs:g}": v for fs, v in out.items()})
