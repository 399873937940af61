"""a-controllers: the end-effector tracking error through the same push for joint position
control, Cartesian impedance and TTC ([Saveriano2015] V, Fig. 6).

Pipeline (the files in the folder), for C in position, impedance, ttc::

    kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json
    kinteach run --robot lwr4 --primitive pick.r1.json --controller C \\
        --teach-script teach/a_controllers_push.toml --duration 9 -o C.mcap --json > C.json

The push (``teach/a_controllers_push.toml``): 25 N along +x at the end effector from 4 s to
7 s, low-passed with a 2 Hz pole; 25 N is above TTC's f_s = 15 N, so TTC swaps the priorities
and lets the teacher move the end effector.

Criterion for "TTC tracks like position control without contact": TTC's free-motion RMS error
below 1 mm (position's own criterion) and within 2x position control's, and impedance's at least
10x TTC's. On the smoothed run reference (``kinteach.sim.setup``, peaks 0.45 m/s) both kinematic
controllers track to a few hundredths of a millimetre (measured: TTC 0.006 mm, position 0.022 mm
RMS over 0.5-4 s: both drive the same stiff joint PD, TTC's IK closes on the measured EE error,
the baseline tracks a joint path solved beforehand), impedance 7.5 mm. (On the earlier raw-time
reference, 2.3 m/s at the HMM's state switches, TTC kept the joints within the LWR's speed
limits while the position baseline did not, and a 4x allowance was used.)

Measures: *free-motion error* = RMS of ||x - x_d|| over 0.5 s .. 4 s (after the start transient,
before the push); *displacement* = the largest ||x - x_d|| while the push acts (interaction
mask). Controls: each claim about one controller is measured on the other kind (a compliant
controller where stiffness or accuracy is claimed, a stiff one where compliance is claimed);
TTC's yielding on TTC with a switching threshold that never fires. No chatter claim: no run
teaches (no refinement reads them) and the 25 N step crosses each threshold once. References:
seed 000's duration method (``kinteach run --method duration``). Short setting: the runs stop
at 8 s instead of 9 s (the push ends at 7 s either way).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
    PAPER_NOTE,
    CpuClock,
    learn_pick,
    read_series,
    run_logged,
    shipped,
    ttc_available,
)
from kinteach.experiments.report import Claim, Report, claim, experiment_report

NAME = "a-controllers"
TITLE = "EE tracking error through the same push: position, impedance, TTC"
PAPER = "seed 000 V, Fig. 6"

CONTROLLERS = ("position", "impedance", "ttc")
TEACH = "a_controllers_push.toml"
FREE_WINDOW_S = (0.5, 4.0)  # free motion: after the start transient, before the push
FREE_ERROR_ACCURATE_M = 0.001  # "tracks accurately": RMS error in free motion below 1 mm
STIFF_DISPLACEMENT_M = 0.010  # "makes teaching impossible": a 25 N push moves it < 10 mm
YIELD_DISPLACEMENT_M = 0.050  # "allows physical guidance": the push moves it > 50 mm
F_NEVER = 1000.0  # N: a switching threshold that never fires (ttc_yields' control)
WORSE_FACTOR = 10.0  # impedance's free-motion error at least this many times TTC's
LIKE_POSITION_FACTOR = 2.0  # TTC's free-motion error at most this many times position control's


def _measures(s) -> tuple[float, float]:
    e = s.error("ee")  # (T,)
    free = (s.t >= FREE_WINDOW_S[0]) & (s.t < FREE_WINDOW_S[1])
    rms = float(np.sqrt(np.mean(e[free] ** 2)))
    disp = float(e[s.mask].max()) if s.mask.any() else 0.0
    return rms, disp


def _missing(name: str, statement: str, paper: str) -> Claim:
    return Claim(name, statement, paper, 0.0, "m", False, "ttc controller not in this build")


def run(out_dir: Path, *, short: bool) -> Report:
    """Run the three controllers through the push and compare (see the module docstring)."""
    from kinteach.experiments.figures_a import errors_figure

    clock = CpuClock()
    _, prim_path, _, _ = learn_pick(out_dir)
    duration = 8.0 if short else 9.0
    teach = shipped("teach", TEACH)
    have_ttc = ttc_available()
    m: dict[str, tuple[float, float]] = {}
    series = []
    for c in CONTROLLERS:
        if c == "ttc" and not have_ttc:
            continue
        r = run_logged(
            out_dir, c, primitive=prim_path, controller=c, teach_script=teach, duration=duration
        )
        s = read_series(r.log, frames=("ee",))
        m[c] = _measures(s)
        series.append((c, s))

    (p_free, p_disp), (i_free, i_disp) = m["position"], m["impedance"]
    comp = "a compliant controller instead: Cartesian impedance"
    stiff = "a stiff controller instead: joint position control"
    claims = [
        claim(
            "position_tracks",
            "position control tracks accurately in free motion (RMS)",
            "accurate tracking",
            p_free,
            "m",
            below=FREE_ERROR_ACCURATE_M,
            control=(comp, i_free),
        ),
        claim(
            "position_stiff",
            "position control: the 25 N push barely moves the EE (max deviation)",
            "makes teaching impossible",
            p_disp,
            "m",
            below=STIFF_DISPLACEMENT_M,
            control=(comp, i_disp),
        ),
        claim(
            "impedance_yields",
            "impedance (S = 200 I): the push moves the EE (max deviation)",
            "allows physical guidance",
            i_disp,
            "m",
            above=YIELD_DISPLACEMENT_M,
            control=(stiff, p_disp),
        ),
    ]
    if have_ttc:
        t_free, t_disp = m["ttc"]
        r = run_logged(
            out_dir,
            "control_ttc_never_switches",
            primitive=prim_path,
            controller="ttc",
            teach_script=teach,
            duration=duration,
            controller_options={"f_s": F_NEVER},
        )
        n_free, n_disp = _measures(read_series(r.log, frames=("ee",)))
        claims += [
            claim(
                "impedance_tracks_worse",
                f"impedance's free-motion RMS error is > {WORSE_FACTOR:g}x TTC's (ratio)",
                "penalizes the EE task without contacts",
                i_free / max(t_free, 1e-12),
                "",
                above=WORSE_FACTOR,
                control=(
                    stiff + " in impedance's place (position / TTC)",
                    p_free / max(t_free, 1e-12),
                ),
            ),
            claim(
                "ttc_tracks",
                "TTC tracks like position control in free motion (RMS)",
                "tracking of position control",
                t_free,
                "m",
                below=FREE_ERROR_ACCURATE_M,
                control=(comp + " in TTC's place", i_free),
            ),
            claim(
                "ttc_like_position",
                f"TTC's free-motion RMS error is < "
                f"{LIKE_POSITION_FACTOR:g}x position control's (ratio)",
                "tracking performances of position controllers",
                t_free / max(p_free, 1e-12),
                "",
                below=LIKE_POSITION_FACTOR,
                control=(
                    comp + " in TTC's place (impedance / position)",
                    i_free / max(p_free, 1e-12),
                ),
            ),
            claim(
                "ttc_yields",
                "TTC yields under the strong push (f > f_s; max deviation)",
                "increased flexibility",
                t_disp,
                "m",
                above=YIELD_DISPLACEMENT_M,
                control=(f"TTC with f_s = {F_NEVER:g} N (T_ic never gets the priority)", n_disp),
            ),
        ]
    else:
        claims += [
            _missing(
                "impedance_tracks_worse",
                "impedance tracks worse than TTC in free motion",
                "penalizes the EE task without contacts",
            ),
            _missing(
                "ttc_tracks",
                "TTC tracks like position control in free motion",
                "tracking of position control",
            ),
            _missing("ttc_yields", "TTC yields under the strong push", "increased flexibility"),
        ]
    fig = "fig6_controllers.png"
    errors_figure(series, out_dir / fig, title="EE tracking error through a 25 N push at 4-7 s")
    notes = [
        PAPER_NOTE,
        "generation: seed 000's duration method on raw time ([Saveriano2015] "
        "III-A, eq. 1 as printed; kinteach run --method duration) for every run's "
        "reference",
    ] + [
        f"{c}: free-motion RMS error {v[0] * 1e3:.3f} mm, max deviation under the push "
        f"{v[1] * 1e3:.1f} mm"
        for c, v in m.items()
    ]
    if not have_ttc:
        notes.append("the ttc controller (kinteach.control.ttc_controller) is not in this build")
    series = {c: {"free_rms_m": v[0], "displacement_m": v[1]} for c, v in m.items()}
    return experiment_report(__name__, short, claims, (fig,), notes, cpu_s=clock.elapsed,
                             series=series)  # fmt: skip
