"""a-batch: the pick-and-place primitive learned in batch from 5 demonstrations, 7 states
([Saveriano2015] V-A, Fig. 2).

Pipeline (the files in the folder)::

    kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.r1.json
    kinteach generate pick.r1.json -o pick.r1.csv
    kinteach plot pick.r1.json demos/pick/demo_0[0-4].csv -o fig2_batch.png

Claims. The demos run at different speeds (8.5-11.8 s) and the HMM uses raw time (docs/design.md
§6), so "inside the envelope" is judged against the time-aligned envelope of the demos, each
held at its last sample after it ends: the per-axis [min, max] over the demos at each time.
The conditional std of the generated motion is reported against the demos' own across-demo
std on the same time grid: the model should not invent spread the data do not have.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kinteach.experiments.common import (
    PAPER_NOTE,
    PAPER_SETTINGS,
    CpuClock,
    learn_pick,
)
from kinteach.experiments.report import Report, claim, experiment_report

NAME = "a-batch"
TITLE = "pick-and-place learned in batch from 5 demonstrations, 7 states"
PAPER = "seed 000 V-A, Fig. 2"

GOAL_MARGIN_M = 0.005  # goal may lie this far beyond the demos' own goal spread
METHOD = "duration"  # [Saveriano2015] III-A's generation, as the paper
ENVELOPE_MARGIN_M = 0.005  # excursion allowed outside the demos' time-aligned envelope


def _held(demos, t: np.ndarray) -> np.ndarray:
    """(E, T, D) demos on the grid ``t``, each held at its last sample after it ends."""
    return np.stack(
        [
            np.column_stack(
                [np.interp(t, d.t - d.t[0], d.data[:, k]) for k in range(d.data.shape[1])]
            )
            for d in demos
        ]
    )


def _measures(prim, tr, demos) -> tuple[float, float, float, float, float]:
    """(goal error, envelope excursion, generated max std, demo goal spread, demo std), m."""
    goals = np.array([d.data[-1] for d in demos])  # (E, 3)
    centre = goals.mean(axis=0)
    spread = float(np.max(np.linalg.norm(goals - centre, axis=1)))
    goal_err = float(np.linalg.norm(tr.mean[-1] - centre))
    H = _held(demos, tr.t)  # (E, T, 3)
    lo, hi = H.min(axis=0), H.max(axis=0)
    excursion = np.maximum(lo - tr.mean, 0.0) + np.maximum(tr.mean - hi, 0.0)  # (T, 3)
    std_gen = float(np.sqrt(tr.var).max())
    std_demo = float(H.std(axis=0).max())
    return goal_err, float(excursion.max()), std_gen, spread, std_demo


def run(out_dir: Path, *, short: bool) -> Report:
    """Learn, generate, check and draw (``short`` changes nothing: learning takes ~1 s)."""
    from kinteach.experiments.figures_a import batch_figure
    from kinteach.hmm import generate
    from kinteach.primitive import save_primitive
    from kinteach.primitive.ops import learn_primitive, trajectory_csv

    clock = CpuClock()
    prim, path, fit, demos = learn_pick(out_dir)
    tr = generate(prim.model)  # continuous ([Lee2011] IV-B): the runs' reference
    tr_d = generate(prim.model, method=METHOD)  # seed 000's own generation (III-A)
    (out_dir / "pick.r1.csv").write_bytes(trajectory_csv(prim, tr))

    goal_err, exc, std_gen, spread, std_demo = _measures(prim, tr, demos)
    # control: the HMM's segmentation switched off -- one state, one regression on time
    ctrl, _ = learn_primitive(demos, n_states=1, n_gaussians=1, name="pick-1state",
                              **PAPER_SETTINGS)  # fmt: skip
    save_primitive(ctrl, out_dir / "control_1state.json", force=True)
    c_goal, c_exc, c_std, _, _ = _measures(ctrl, generate(ctrl.model), demos)
    d_goal, d_exc, d_std, _, _ = _measures(prim, tr_d, demos)
    cd_goal, _, cd_std, _, _ = _measures(ctrl, generate(ctrl.model, method=METHOD), demos)
    off = "one state instead of 7 (no segmentation)"
    tmu = prim.model.state_gaussians()[0][:, 0]  # (N,) state mean times
    objective = np.asarray(fit.objectives if fit.objectives else fit.log_likelihoods)
    drops = int(np.sum(np.diff(objective) < -1e-9 * np.abs(objective[1:]))) if objective.size else 0

    claims = (
        claim(
            "goal_within_spread",
            f"the generated goal lies within the demos' goal spread (+{GOAL_MARGIN_M * 1e3:g} mm)",
            "reaches the demonstrated goal p",
            goal_err,
            "m",
            below=spread + GOAL_MARGIN_M,
            control=(off, c_goal),
        ),
        claim(
            "mean_inside_envelope",
            "the generated mean stays inside the demos' time-aligned "
            f"envelope (+{ENVELOPE_MARGIN_M * 1e3:g} mm)",
            "red line among the demos (Fig. 2)",
            exc,
            "m",
            below=ENVELOPE_MARGIN_M,
            control=(off, c_exc),
        ),
        claim(
            "generated_std_max",
            "the generated maximum conditional std is no larger than "
            "the demos' own across-demo std (raw time)",
            "not given (Fig. 2 ellipses)",
            std_gen,
            "m",
            below=std_demo + 1e-12,
            control=(off, c_std),
        ),
        claim(
            "duration_goal_within_spread",
            "seed 000's duration method: the generated goal "
            f"lies within the demos' goal spread (+{GOAL_MARGIN_M * 1e3:g} mm)",
            "reaches the demonstrated goal p",
            d_goal,
            "m",
            below=spread + GOAL_MARGIN_M,
            control=(off, cd_goal),
        ),
        claim(
            "duration_std_max",
            "seed 000's duration method: the generated maximum "
            "conditional std is no larger than the demos' across-demo std",
            "not given (Fig. 2 ellipses)",
            d_std,
            "m",
            below=std_demo + 1e-12,
            control=(off, cd_std),
        ),
    )
    fig = "fig2_batch.png"
    batch_figure(prim, demos, out_dir / fig)
    notes = (
        PAPER_NOTE,
        f"primitive {path.name}: {prim.model.n_states} states, EM {fit.iterations} iterations, "
        f"converged {fit.converged}",
        f"demo goal spread {spread * 1e3:.2f} mm; generated goal {goal_err * 1e3:.2f} mm from "
        "the demos' mean goal",
        f"generated max conditional std {std_gen * 1e3:.1f} mm against the demos' across-demo "
        f"std {std_demo * 1e3:.1f} mm (raw time; demos of 8.5-11.8 s)",
        f"invariants, checked here and by tests/hmm but not claims (nothing to switch off): "
        f"EM objective falls {drops + int(fit.fell)}; smallest gap between state mean times "
        f"{float(np.min(np.diff(tmu))):.3f} s (left-to-right, time-ordered)",
        f"control (control_1state.json, one state): goal {c_goal * 1e3:.1f} mm off, "
        f"{c_exc * 1e3:.1f} mm outside the envelope, std {c_std * 1e3:.1f} mm",
        f"generation: the continuous method ([Lee2011] IV-B, the runs' reference; "
        f"{tr.t[-1]:.2f} s) for the first three claims, seed 000's duration method "
        f"([Saveriano2015] III-A: a per-state phase, expected stays 1/(1 - a_ii), GMR within the "
        f"state; {tr_d.t[-1]:.2f} s) for the duration_* claims; both on raw time, eq. 1's blend",
        f"not claimed: the duration method's mean leaves the demos' time-aligned envelope by "
        f"{d_exc * 1e3:.1f} mm (the 5 mm margin fails): its expected stays make the motion "
        f"{tr_d.t[-1]:.2f} s, longer than every demo (8.5-11.8 s), so on the demos' clock it lags",
    )
    series = {"state_times_s": tmu.tolist(), "goal": tr.mean[-1].tolist()}
    return experiment_report(__name__, short, claims, (fig,), notes, cpu_s=clock.elapsed,
                             series=series)  # fmt: skip
