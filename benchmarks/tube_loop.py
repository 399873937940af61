"""Real-time factor of the justin19 tube loop ([Lee2011] eq. 7) beside the bare loop.

Run:  python benchmarks/tube_loop.py [--seconds 5] [--repeat 2] [--log] [--parts] [--profile]

One process, ``OPENBLAS_NUM_THREADS=1`` (as the CLI): a hold primitive over [Lee2011] VI's
frames (``tests/sim/test_tube_run.motion_primitive``'s recipe: three FK demos near home), the
55 N elbow step of ``teach/elbow_55N_step.toml``, ``--seconds`` of sim time:

- ``bare``: ``mj_step1``, state read, ``Robot.dynamics().compute_all_terms`` +
  ``updateFramePlacements``, gravity torque, ``mj_step2`` (the floor on this stack);
- ``tube``: ``kinteach.sim.simulate`` with the tube controller (no log; ``--log`` adds a run
  with the MCAP log written to a temporary file);
- ``controller``: ``TubeController.step`` alone, per call, at the state the run ended in;
- ``--parts``: per-call CPU cost (best of 7 batches) of the pieces this loop pays per step, at
  a state off a *moving* reference in mid-run (so ``M qdd_d + C qd_d`` is computed): the coupled
  dynamics, the whole controller step (damping amortized) and its frame errors, damping update
  and rnea pair.

RTF = sim seconds / seconds, best of ``--repeat``; wall and process-CPU both, and the 1-minute
load average before and after (the machine is shared: CPU time is the steadier figure).
Target (issue 6): >= 10x real time for the tube loop on justin19.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def hold_primitive():
    """The hold primitive of the tube tests (all of [Lee2011] VI's frames)."""
    sys.path.insert(0, str(ROOT / "tests" / "sim"))
    from test_tube_run import motion_primitive

    return motion_primitive(duration=1.0, amplitude=1e-3, states=2)


def bare_loop(setup) -> tuple[float, float]:
    """(wall s, cpu s) of the stripped loop over the setup's steps."""
    import mujoco
    import pinocchio as pin

    mj = setup.mj
    m, d = mj.model, mujoco.MjData(mj.model)
    mj.set_state(d, setup.q0, np.zeros(setup.pin_model.nv))
    pm, pd = setup.pin_model, setup.pin_data
    qi, vi, ai = mj.qpos_index, mj.dof_index, mj.actuator_index
    all_terms = setup.robot.dynamics().compute_all_terms
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(setup.steps):
        mujoco.mj_step1(m, d)
        all_terms(pm, pd, d.qpos[qi], d.qvel[vi])
        pin.updateFramePlacements(pm, pd)
        d.ctrl[ai] = pd.g
        mujoco.mj_step2(m, d)
    return time.perf_counter() - w0, time.process_time() - c0


def tube_run(cfg, log_path: Path | None) -> tuple[float, float, object]:
    """(wall s, cpu s, setup) of ``simulate`` (prepare excluded)."""
    from kinteach.record import open_run_log
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    setup = prepare(cfg)
    w0, c0 = time.perf_counter(), time.process_time()
    if log_path is None:
        simulate(setup)
    else:
        with open_run_log(log_path, force=True, metadata=setup.metadata,
                          urdf_text=setup.robot.urdf_text) as log:  # fmt: skip
            simulate(setup, log=log)
    return time.perf_counter() - w0, time.process_time() - c0, setup


def per_call_us(f, number: int = 1000, batches: int = 7) -> float:
    """Best-of-``batches`` process-CPU microseconds per call of ``f()``."""
    f()
    best = np.inf
    for _ in range(batches):
        c0 = time.process_time()
        for _ in range(number):
            f()
        best = min(best, time.process_time() - c0)
    return best / number * 1e6


def parts(setup) -> None:
    """Print the per-call costs of ``--parts`` (module docstring)."""
    import pinocchio as pin

    ctrl = setup.controller
    pm, pd = setup.pin_model, setup.pin_data
    dyn = setup.robot.dynamics()
    k = int(np.argmax(np.abs(ctrl.Vq).max(axis=1)))  # the fastest reference sample
    t = k * setup.config.dt
    rng = np.random.default_rng(0)
    q = ctrl.Pq[k] + 0.02 * rng.standard_normal(pm.nv)
    qd = 0.2 * rng.standard_normal(pm.nv)
    dyn.compute_all_terms(pm, pd, q, qd)
    pin.updateFramePlacements(pm, pd)
    ctrl.reset(0.0, q, qd)
    qd_d, a2 = ctrl.Vq[k], 2.0 * ctrl.Aq[k]
    rows = {
        "dynamics().compute_all_terms": lambda: dyn.compute_all_terms(pm, pd, q, qd),
        "updateFramePlacements": lambda: pin.updateFramePlacements(pm, pd),
        "controller step (moving ref)": lambda: ctrl.step(t, q, qd),
        "  frame errors + Jacobians": lambda: ctrl._errors(k),
        "  damping update (1 in 20)": ctrl._update_damping,
        "  rnea pair (M qdd_d + C qd_d)": lambda: (
            pin.rnea(pm, ctrl._cdata, q, qd + qd_d, a2),
            pin.rnea(pm, ctrl._cdata, q, qd - qd_d, -a2),
        ),
    }
    print(f"  parts (us cpu per call, isolated; reference sample {k}, |qd_d| max "
          f"{np.abs(qd_d).max():.2e} rad/s):")  # fmt: skip
    for name, f in rows.items():
        print(f"    {name:32s} {per_call_us(f, 200 if 'damping' in name else 1000):7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--log", action="store_true", help="also time a logged run")
    ap.add_argument("--parts", action="store_true", help="per-call cost of the loop's pieces")
    ap.add_argument("--profile", action="store_true", help="cProfile one unlogged run")
    a = ap.parse_args()

    from kinteach.resources import data_dir
    from kinteach.sim.config import RunConfig

    cfg = RunConfig("justin19", hold_primitive(), controller="tube", duration=a.seconds,
                    teach_script=str(data_dir("teach") / "elbow_55N_step.toml"))  # fmt: skip
    load0 = os.getloadavg()[0]
    rows = {}
    setup = None
    for _ in range(a.repeat):
        w, c, setup = tube_run(cfg, None)
        best = rows.get("tube", (np.inf, np.inf))
        rows["tube"] = (min(best[0], w), min(best[1], c))
        w, c = bare_loop(setup)
        best = rows.get("bare", (np.inf, np.inf))
        rows["bare"] = (min(best[0], w), min(best[1], c))
        if a.log:
            with tempfile.TemporaryDirectory() as tmp:
                w, c, _ = tube_run(cfg, Path(tmp) / "run.mcap")
            best = rows.get("tube+log", (np.inf, np.inf))
            rows["tube+log"] = (min(best[0], w), min(best[1], c))
    load1 = os.getloadavg()[0]
    print(f"justin19 tube loop, {a.seconds:g} s sim, best of {a.repeat}; "
          f"load average {load0:.2f} -> {load1:.2f} on {os.cpu_count()} cores")  # fmt: skip
    for name, (w, c) in rows.items():
        print(f"  {name:9s} RTF wall {a.seconds / w:6.2f}x  cpu {a.seconds / c:6.2f}x  "
              f"({1e6 * c / setup.steps:6.1f} us cpu/step)")  # fmt: skip
    ctrl = setup.controller
    t_end = (setup.steps - 1) * setup.config.dt
    q, qd = setup.q0.copy(), np.zeros(setup.pin_model.nv)
    n = 2000
    us = timeit.timeit(lambda: ctrl.step(t_end, q, qd), number=n) / n * 1e6
    print(f"  controller step {us:.1f} us per call (damping every {ctrl.damping_every} steps, "
          f"{len(ctrl.frames)} tube frames)")  # fmt: skip
    if a.parts:
        parts(setup)
    if a.profile:
        import cProfile
        import pstats

        from kinteach.sim.loop import simulate
        from kinteach.sim.setup import prepare

        s = prepare(cfg)
        pr = cProfile.Profile()
        pr.enable()
        simulate(s)
        pr.disable()
        pstats.Stats(pr).sort_stats("tottime").print_stats(15)


if __name__ == "__main__":
    main()
