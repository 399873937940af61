"""Real-time factor of the closed loop, beside the same loop stripped to MuJoCo + Pinocchio.

Run:  python benchmarks/sim_loop.py [--seconds 10] [--robots lwr4,justin19] [--repeat 3]
                                    [--controllers impedance,ttc] [--blas-threads 1] [--numpy]
                                    [--teach push|guide] [--no-memory] [--no-parts] [--profile]

For each robot and controller (impedance on both robots, TTC on the LWR when
kinteach/control/ttc_controller.py exists; a small line primitive, a 20 N teacher push on the
primitive's frame; ``--teach guide``: a guiding hand instead, as in a teaching run), in one
process:
- ``bare``: ``mj_step1``, state read, ``pin.computeAllTerms`` + ``updateFramePlacements``,
  gravity torque, ``mj_step2`` -- the floor any loop on this stack pays;
- ``simulate``: the full ``kinteach.sim.simulate`` without a log, and with the MCAP log written
  to a temporary file as ``kinteach run`` writes it (``RunLogWriter`` with the run's metadata
  and URDF; topics at 100 Hz, /tf at ``kinteach.sim.loop.TF_RATE_HZ``): from a log process
  (``BackgroundRunLogWriter``, the default) and, as ``sync log``, in the loop's process.
RTF = sim seconds / seconds, best of ``--repeat`` runs; wall-clock and process-CPU figures are
both printed (the machine may be shared: CPU time is the steadier one), with each one's ratio
to the bare loop. Memory: tracemalloc peak of a logged run of half and of the full duration, to
show it flat (the log streams to disk). Parts: the per-call cost of each component, timed in
isolation at the state the logged run ended in (inside the loop each costs ~1.3x more: MuJoCo
and Pinocchio evict the caches between calls).
Targets (issue 3): >= 20x real time for the LWR, >= 10x for justin19, within 3x of the bare loop;
(issue 4) the TTC loop >= 20x for the LWR.
The per-step laws run as C kernels when they were built (``kinteach.native``; the header says
which); ``--numpy`` adds a logged run with them off (the numpy laws), for the ratio.

``OPENBLAS_NUM_THREADS`` is set (``--blas-threads``, default 1, as ``kinteach`` CLI runs do)
before numpy is imported: a multi-threaded OpenBLAS spends more on waking its threads than on
the 6x6 products and solves of this loop.
"""

from __future__ import annotations

import argparse
import os
import sys


def _blas_threads_from_argv() -> None:
    """Set OPENBLAS_NUM_THREADS before numpy loads (it reads the variable once, at import)."""
    n = "1"
    for i, a in enumerate(sys.argv):
        if a == "--blas-threads" and i + 1 < len(sys.argv):
            n = sys.argv[i + 1]
        elif a.startswith("--blas-threads="):
            n = a.split("=", 1)[1]
    if n != "default":
        os.environ["OPENBLAS_NUM_THREADS"] = n


_blas_threads_from_argv()

import cProfile  # noqa: E402
import io  # noqa: E402
import pstats  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FRAME = {"lwr4": "ee", "justin19": "r_hand"}


def line_primitive(robot_name: str):
    """A 4-state primitive learned from 3 min-jerk lines (1 s, 8 cm) at the frame's home."""
    import pinocchio as pin

    from kinteach.hmm import learn
    from kinteach.primitive import Primitive
    from kinteach.robot import load_robot

    robot = load_robot(robot_name)
    model, data = robot.pinocchio()
    pin.framesForwardKinematics(model, data, robot.home)
    frame = FRAME[robot_name]
    p0 = data.oMf[robot.frame_id(model, frame)].translation.copy()
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    h = 10 * t**3 - 15 * t**4 + 6 * t**5
    seqs = [
        (
            t,
            p0
            + h[:, None] * np.array([0.05, -0.05, 0.04])
            + 2e-4 * rng.standard_normal((t.size, 3)),
        )
        for _ in range(3)
    ]
    model_hmm, _ = learn(seqs, 4, rng=np.random.default_rng(0))
    return Primitive(model_hmm, ("x", "y", "z"), frame=frame, name="bench-line")


def push_script(frame: str, tmp: Path) -> Path:
    p = tmp / f"push_{frame}.toml"
    p.write_text(
        f'name = "20 N push"\n[[force]]\nframe = "{frame}"\nstart = 0.5\n'
        "direction = [0.0, 0.0, -1.0]\nmagnitude = 20.0\n"
    )
    return p


def guide_script(frame: str, tmp: Path, seconds: float, target) -> Path:
    """A guiding hand (a spring, as ``teach/new_goal.toml``) pulling the frame 6 cm aside
    from 0.5 s to 80 % of the run: forces that change every step and hover around TTC's
    thresholds (transitions, two or three definitions active)."""
    p = tmp / f"guide_{frame}.toml"
    x, y, z = (float(v) for v in target)
    p.write_text(
        f'name = "guide"\n[[guide]]\nframe = "{frame}"\nstart = 0.5\nstop = {0.8 * seconds:g}\n'
        f"target = [{x!r}, {y!r}, {z!r}]\nstiffness = 2000.0\ndamping = 60.0\n"
        "max_force = 40.0\nramp = 0.3\nescalate = 20.0\nescalate_above = 0.02\n"
        "escalate_max = 80.0\n"
    )
    return p


def config(robot: str, prim, script: Path, seconds: float, controller: str = "impedance"):
    from kinteach.sim.config import RunConfig

    return RunConfig(robot, prim, controller=controller, teach_script=script, duration=seconds)


def cases(robots: str, controllers: str) -> list[tuple[str, str]]:
    """(robot, controller) pairs: each controller on each robot it applies to (TTC: the LWR,
    when ``kinteach/control/ttc_controller.py`` exists)."""
    out = []
    have_ttc = (ROOT / "kinteach" / "control" / "ttc_controller.py").exists()
    for robot in robots.split(","):
        for c in controllers.split(","):
            if c == "ttc" and (robot != "lwr4" or not have_ttc):
                continue
            out.append((robot, c))
    return out


def bare_loop(setup) -> tuple[float, float]:
    """(wall s, cpu s) of the stripped loop over the setup's steps."""
    import mujoco
    import pinocchio as pin

    mj = setup.mj
    m, d = mj.model, mujoco.MjData(mj.model)
    mj.set_state(d, setup.q0, np.zeros(setup.pin_model.nv))
    pm, pd = setup.pin_model, setup.pin_data
    qi, vi, ai = mj.qpos_index, mj.dof_index, mj.actuator_index
    all_terms = pin.computeAllTerms
    if getattr(setup.robot, "passive_joints", ()):  # as the loop: mimic joints
        all_terms = setup.robot.dynamics().compute_all_terms
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(setup.steps):
        mujoco.mj_step1(m, d)
        q = d.qpos[qi]
        qd = d.qvel[vi]
        all_terms(pm, pd, q, qd)
        pin.updateFramePlacements(pm, pd)
        d.ctrl[ai] = pd.g
        mujoco.mj_step2(m, d)
    return time.perf_counter() - w0, time.process_time() - c0


def full(setup, log_path: Path | None, background: bool | None = None) -> tuple[float, float]:
    """(wall s, cpu s) of ``simulate``, writing the log as ``kinteach run`` does (a log process,
    ``BackgroundRunLogWriter``; ``background=False``: the synchronous writer). Wall time runs
    until the log is closed and in place; CPU time is this process's only."""
    from kinteach.record import open_run_log
    from kinteach.sim.loop import simulate

    w0, c0 = time.perf_counter(), time.process_time()
    if log_path is None:
        simulate(setup, None)
    else:
        with open_run_log(
            log_path,
            force=True,
            metadata=setup.metadata,
            urdf_text=setup.robot.urdf_text,
            background=background,
        ) as log:
            simulate(setup, log)
    return time.perf_counter() - w0, time.process_time() - c0


def peak_memory(
    robot: str, prim, script: Path, seconds: float, tmp: Path, controller: str
) -> tuple[float, float]:
    """(tracemalloc peak [MiB] of a logged run in this process, setup excluded; the log
    process's largest private memory [MiB] (Private_Clean + Private_Dirty of
    /proc/PID/smaps_rollup, sampled every 50 ms while it runs; a forked log process shares the
    rest with this one), NaN if unknown)."""
    import threading

    from kinteach.record import open_run_log
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare

    setup = prepare(config(robot, prim, script, seconds, controller))
    hwm = [float("nan")]
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    with open_run_log(
        tmp / "mem.mcap", force=True, metadata=setup.metadata, urdf_text=setup.robot.urdf_text
    ) as log:
        done = threading.Event()

        def watch() -> None:  # the log process's own memory until the run ends
            while not done.wait(0.05):
                proc = getattr(log, "_proc", None)  # started once some records wait
                if proc is None:
                    continue
                try:  # private pages only: a forked log process shares this one's
                    with open(f"/proc/{proc.pid}/smaps_rollup") as f:
                        kb = sum(
                            int(line.split()[1])
                            for line in f
                            if line.startswith(("Private_Clean:", "Private_Dirty:"))
                        )
                    hwm[0] = max(kb / 1024, 0.0 if hwm[0] != hwm[0] else hwm[0])
                except OSError:
                    return

        th = threading.Thread(target=watch, daemon=True)
        th.start()
        try:
            simulate(setup, log)
        finally:
            done.set()
            th.join()
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return peak / 2**20, hwm[0]


def parts(setup) -> dict[str, float]:
    """Per-call CPU cost [us] of each component, in isolation, at the setup's current state
    (call after a run: ``pin_data`` then holds its last step)."""
    import mujoco
    import pinocchio as pin

    from kinteach.record import open_run_log
    from kinteach.sim.loop import _Loop
    from kinteach.sim.samples import SampleLog

    pm, pd = setup.pin_model, setup.pin_data
    mj = setup.mj
    loop = _Loop(setup, None, None)
    bg_dir = tempfile.TemporaryDirectory()
    bg_log = open_run_log(Path(bg_dir.name) / "parts.mcap")  # a BackgroundRunLogWriter
    applier, frames = loop.teaching.applier, loop.teaching.force_frames
    # samples without /tf (tf_every: never after the first), from each writer
    sync = SampleLog(setup, open_run_log(io.BytesIO()), applier, frames, 10**9, loop.kernels)
    bg = SampleLog(setup, bg_log, applier, frames, 10**9, loop.kernels)
    sync.samples = bg.samples = 1
    d = loop.d
    mujoco.mj_step1(mj.model, d)
    q, qd = d.qpos[loop.plant.qi].copy(), d.qvel[loop.plant.vi].copy()
    all_terms = pin.computeAllTerms
    if getattr(setup.robot, "passive_joints", ()):
        all_terms = setup.robot.dynamics().compute_all_terms
    all_terms(pm, pd, q, qd)
    pin.updateFramePlacements(pm, pd)
    from kinteach.teach import Teacher

    ctrl, est = setup.controller, setup.estimator
    teacher = Teacher(setup.teach_script, setup.config.dt)  # a fresh one: its clock starts here
    tau = ctrl.step(1.0, q, qd)
    push = {setup.driven[0].name: 20.0}
    ref_now = {setup.driven[0].name: setup.driven[0].reference.table[0][-1].tolist()}
    clock = [1.0]
    points = {  # a guiding hand's frames: position, velocity, reference (as the loop passes)
        g.frame: (pd.oMf[setup.frame_ids[g.frame]].translation, np.zeros(3), None)
        for g in setup.teach_script.guides
    }

    def tick() -> float:
        clock[0] += setup.config.dt
        return clock[0]

    cases = {
        "pinocchio computeAllTerms+frames": lambda: (
            all_terms(pm, pd, q, qd),
            pin.updateFramePlacements(pm, pd),
        ),
        "controller.step": lambda: ctrl.step(1.0, q, qd),
        "observer step": lambda: est.step(q, qd, tau, pd, False),
        "observer + contact resolve": lambda: est.step(q, qd, tau, pd, True),
        "teacher.forces + apply": lambda: applier.write(d, teacher.forces(tick(), points)),
        "log sample (no /tf)": lambda: sync.write(tick(), q, qd, tau, ref_now, push),
        "log /tf": lambda: sync.transforms(tick()),
        "log sample, background writer": lambda: bg.write(tick(), q, qd, tau, ref_now, push),
    }
    out = {}
    for name, f in cases.items():
        n = 500
        best = min(timeit.repeat(f, number=n, repeat=3, timer=time.process_time))
        out[name] = best / n * 1e6
    bg_log.close()
    bg_dir.cleanup()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--robots", default="lwr4,justin19")
    ap.add_argument(
        "--controllers", default="impedance,ttc", help="impedance, ttc (LWR only), position"
    )
    ap.add_argument("--repeat", type=int, default=3, help="runs per variant; the best is shown")
    ap.add_argument(
        "--blas-threads", default="1", help="OPENBLAS_NUM_THREADS ('default': leave unset)"
    )
    ap.add_argument(
        "--teach",
        choices=("push", "guide"),
        default="push",
        help="the teacher: a 20 N push from 0.5 s on (default), or a guiding hand (a spring "
        "toward a point 6 cm aside, 0.5 s to 80 %% of the run)",
    )
    ap.add_argument("--profile", action="store_true", help="cProfile the logged LWR run")
    ap.add_argument("--no-memory", action="store_true")
    ap.add_argument("--no-parts", action="store_true")
    ap.add_argument(
        "--numpy",
        action="store_true",
        help="add a logged run with the C kernels off (kinteach.native: the numpy laws)",
    )
    args = ap.parse_args()
    from kinteach import native
    from kinteach.sim.loop import TF_RATE_HZ
    from kinteach.sim.setup import prepare

    T = args.seconds
    print(
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}, "
        f"{T:g} s sim, best of {args.repeat}, log at 100 Hz with /tf at {TF_RATE_HZ:g} Hz, "
        f"C kernels: {native.status()}"
    )
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        for robot, controller in cases(args.robots, args.controllers):
            prim = line_primitive(robot)
            if args.teach == "guide":
                end = np.asarray(prim.model.means)[-1].reshape(-1)[-3:]  # last state, m
                goal = end + np.array([0.0, 0.06, 0.0])  # m, world
                script = guide_script(FRAME[robot], tmp, T, goal)
                what = f"a guiding hand on {FRAME[robot]} (a spring to a point 6 cm aside)"
            else:
                script = push_script(FRAME[robot], tmp)
                what = f"20 N push on {FRAME[robot]}"

            cfg = config(robot, prim, script, T, controller)
            runs: dict[str, list[tuple[float, float]]] = {
                "bare": [],
                "simulate (no log)": [],
                "simulate (log)": [],
                "simulate (sync log)": [],
            }
            for _ in range(args.repeat):
                runs["bare"].append(bare_loop(prepare(cfg)))
                runs["simulate (no log)"].append(full(prepare(cfg), None))
                last = prepare(cfg)
                runs["simulate (log)"].append(full(last, tmp / "run.mcap"))
                runs["simulate (sync log)"].append(full(prepare(cfg), tmp / "s.mcap", False))
                if args.numpy and native.kernels() is not None:
                    with native.numpy_only():  # the forms are bound as a run starts
                        numpy_run = full(prepare(cfg), tmp / "n.mcap")
                    runs.setdefault("log, numpy laws", []).append(numpy_run)
            rows = {k: (min(w for w, _ in v), min(c for _, c in v)) for k, v in runs.items()}
            steps = round(T / cfg.dt)
            print(f"\n{robot}: {controller}, {T:g} s sim, {what}")
            bw, bc = rows["bare"]
            for name, (w, c) in rows.items():
                print(
                    f"  {name:19s} RTF wall {T / w:6.1f}x  cpu {T / c:6.1f}x   "
                    f"ratio to bare: wall {w / bw:4.2f}  cpu {c / bc:4.2f}   "
                    f"({c / steps * 1e6:5.1f} us/step cpu)"
                )
            if not args.no_memory:
                m5, r5 = peak_memory(robot, prim, script, T / 2, tmp, controller)
                m10, r10 = peak_memory(robot, prim, script, T, tmp, controller)
                print(
                    f"  peak memory: loop (traced) {T / 2:g} s run {m5:.2f} MiB, {T:g} s run "
                    f"{m10:.2f} MiB; log process (private) {r5:.1f} MiB, {r10:.1f} MiB"
                )
            if not args.no_parts:
                print("  parts (us per call, cpu, isolated):")
                for name, us in parts(last).items():
                    print(f"    {name:34s} {us:7.1f}")
            if args.profile and robot == "lwr4" and controller == "impedance":
                setup = prepare(cfg)
                pr = cProfile.Profile(time.process_time)
                pr.enable()
                full(setup, tmp / "prof.mcap")
                pr.disable()
                s = io.StringIO()
                pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(20)
                print(s.getvalue())
    sys.stdout.flush()


if __name__ == "__main__":
    main()
