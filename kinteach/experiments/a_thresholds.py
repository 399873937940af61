"""a-thresholds: the same elbow push under TTC with f_s = 5, 30 and 15 N, f_i = 5 N
([Saveriano2015] V-A.2 i-iii, Fig. 7).

Pipeline (the files in the folder), for FS in 5, 30, 15::

    kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json
    kinteach run --robot lwr4 --primitive pick.r1.json --controller ttc --f-i 5 --f-s FS \\
        --teach-script teach/a_elbow_push.toml -o fs$FS.mcap --json > fs$FS.json

Claims (from each run's TTC summary and log): f_s = f_i = 5 N inserts T_ic directly as the
first priority (the first transition goes to [T_ic, T_ee]); f_s = 30 N keeps T_ic in the null
space of T_ee (no time in [T_ic, T_ee]); f_s = 15 N switches back and forth (>= 2 transitions
with some time in [T_ic, T_ee]); the EE error stays < 3 mm while the tasks do not conflict
(f_s = 30: T_ic in the null space only). ``short`` changes nothing (three runs of ~12 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
    CpuClock,
    learn_pick,
    read_series,
    require_ttc,
    run_logged,
    shipped,
)
from kinteach.experiments.report import Report, claim

NAME = "a-thresholds"
TITLE = "elbow push under TTC with f_s = 5, 30, 15 N (f_i = 5 N)"
PAPER = "seed 000 V-A.2 i-iii, Fig. 7"

F_I = 5.0
F_S = (5.0, 30.0, 15.0)
TEACH = "a_elbow_push.toml"
EE_ERROR_M = 0.003  # "relatively small (less than 3 mm)"
T3 = "[T_ic, T_ee]"


def run(out_dir: Path, *, short: bool) -> Report:
    """Three runs of the same push, one per f_s (see the module docstring)."""
    from kinteach.experiments.figures_a import weights_error_figure

    require_ttc(NAME)
    clock = CpuClock()
    _, prim_path, _, _ = learn_pick(out_dir)
    out: dict[float, dict] = {}
    series = []
    for fs in F_S:
        r = run_logged(out_dir, f"fs{fs:g}", primitive=prim_path, controller="ttc",
                       teach_script=shipped("teach", TEACH),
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
        }
        series.append((f"f_i = {F_I:g} N, f_s = {fs:g} N", s))
    first = out[5.0]["transitions"][0]["to"] if out[5.0]["transitions"] else ""
    claims = (
        claim("fs5_direct_first_priority", "f_s = f_i = 5 N: the first transition goes to "
              "[T_ic, T_ee] (1 = yes)", "T_ic inserted directly as first priority (Fig. 7a)",
              float(first == T3), "", above=0.5),
        claim("fs30_nullspace_only", "f_s = 30 N: time spent in [T_ic, T_ee]",
              "T_ic always in the null space of T_ee (Fig. 7b)", out[30.0]["time_in"].get(T3, 0.0),
              "s", below=1e-9),
        claim("fs30_ee_error", "f_s = 30 N (no conflict): EE error during the push",
              "< 3 mm", out[30.0]["ee_error_interaction_m"], "m", below=EE_ERROR_M),
        claim("fs15_transitions", "f_s = 15 N: number of transitions",
              "transitions between T_ic and T_ee (Fig. 7c)", float(len(out[15.0]["transitions"])),
              "", above=1.5),
        claim("fs15_swaps", "f_s = 15 N: time spent in [T_ic, T_ee]", "priority swapped",
              out[15.0]["time_in"].get(T3, 0.0), "s", above=0.0),
        claim("fs5_ee_error", "f_s = 5 N: EE error during the push",
              "< 3 mm when the tasks do not conflict", out[5.0]["ee_error_interaction_m"], "m",
              below=EE_ERROR_M),
    )
    fig = "fig7_thresholds.png"
    weights_error_figure(series, out_dir / fig, definitions=out[15.0]["definitions"],
                         title="barycentric coordinates and EE error for f_s = 5, 30, 15 N")
    notes = tuple(
        f"f_s = {fs:g} N: transitions "
        + ", ".join(f"{x['t']:.2f} s -> {x['to']}" for x in v["transitions"])
        + f"; EE error max {v['ee_error_max_m'] * 1e3:.1f} mm, during the push "
        f"{v['ee_error_interaction_m'] * 1e3:.1f} mm"
        for fs, v in out.items()
    ) + (f"cpu {clock.elapsed:.1f} s",)
    return Report(NAME, TITLE, PAPER, short, claims, (fig,), notes,
                  series={f"{fs:g}": v for fs, v in out.items()})
