"""Sweep throughput: the same runs as a shell loop of ``kinteach run``, on the local pool with
1 and 2 workers, and on a Dask LocalCluster of 2 worker processes; and Dask's per-task cost.

Run:  python benchmarks/sweep.py [--tasks 8] [--duration 2.0] [--out DIR] [--json]

The runs: the shipped pick primitive on the LWR under TTC, ``--duration`` s of sim each, a
sideways push whose magnitude the grid varies (``--tasks`` values from 10 to 30 N). Each engine
writes into a fresh folder, so every task runs (nothing is skipped). Runs per minute =
tasks / wall seconds * 60, wall seconds from the start of the command (the shell loop) or of
``run_sweep`` (the pool: spawning its workers, which import kinteach once each, is counted;
Dask: a cluster started and warmed before the timing, as a running cluster is).

Dask's per-task overhead, two ways: (1) ``noop``: the round trip of ``--noop`` trivial tasks
submitted as the sweep submits (a window of 2 per worker) over the cluster's 2 workers,
wall / tasks * workers; (2) ``in sweep``: (the sweep's ``tasks_wall_s`` * workers - sum of
the tasks' own ``timing.task_s``) / tasks, what a real sweep pays per task beyond running it
(scheduler, serialization, writing the row, idle workers at the tail). The same figure is
given for the local pool (there it includes spawning the workers and their imports).

Targets (issue 17): the pool beats the shell loop by >= workers x 0.8; Dask's per-task overhead
< 50 ms. The machine may be shared: the table prints the CPU count and the 1-minute load.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

PUSH = (
    'name = "side push"\n[[force]]\nframe = "ee"\nstart = 0.5\ndirection = [1.0, 0.0, 0.0]\n'
    "magnitude = 20.0\nfilter = { order = 2, cutoff_hz = 2.0 }\n"
)


def _spec(folder: Path, tasks: int, duration: float) -> Path:
    from kinteach.resources import data_dir

    (folder / "push.toml").write_text(PUSH)
    mags = ", ".join(f"{10.0 + 20.0 * i / max(1, tasks - 1):.3f}" for i in range(tasks))
    spec = folder / "bench.toml"
    spec.write_text(
        f'name = "bench"\n[base]\nrobot = "lwr4"\n'
        f'primitive = "{data_dir("primitives")}/pick.json"\n'
        f'controller = "ttc"\nteach-script = "push.toml"\nduration = {duration}\n'
        f'[grid]\n"teach.force.0.magnitude" = [{mags}]\n'
    )
    return spec


def shell_loop(spec_path: Path, out: Path) -> float:
    """The same tasks as ``kinteach run`` commands in a bash loop; returns wall seconds."""
    from kinteach.sweep import iter_tasks, load_sweep_spec
    from kinteach.sweep.teach_fields import dumps_toml, set_teach_fields, teach_document

    out.mkdir(parents=True)
    spec = load_sweep_spec(spec_path)
    lines = ["set -e"]
    kinteach = shutil.which("kinteach") or f"{sys.executable} -m kinteach"
    for task in iter_tasks(spec):
        o = task.options
        teach = out / f"{task.index}.toml"
        teach.write_text(
            dumps_toml(set_teach_fields(teach_document(o["teach-script"]), task.teach))
        )
        lines.append(
            f"{kinteach} run --robot {o['robot']} --primitive {o['primitive']} --controller "
            f"{o['controller']} --teach-script {teach} --duration {o['duration']} "
            f"-o {out}/{task.index}.mcap --json > {out}/{task.index}.json"
        )
    script = out / "loop.sh"
    script.write_text("\n".join(lines) + "\n")
    t0 = time.perf_counter()
    subprocess.run(["bash", str(script)], check=True, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def pool(spec_path: Path, out: Path, jobs: int) -> tuple[float, float, list[float]]:
    """(wall s, tasks' wall s, task seconds) of the sweep on the local pool."""
    from kinteach.sweep import load_sweep_spec, run_sweep

    t0 = time.perf_counter()
    report = run_sweep(load_sweep_spec(spec_path), out, jobs=jobs)
    return time.perf_counter() - t0, report.tasks_wall_s, _task_s(report.results_jsonl)


def _task_s(jsonl: str) -> list[float]:
    rows = [json.loads(line) for line in Path(jsonl).read_text().splitlines()]
    assert all(r["status"] == "ok" for r in rows), [r["cause"] for r in rows]
    return [r["timing"]["task_s"] for r in rows]


def _noop(x: int) -> int:
    return x


def dask(spec_path: Path, out: Path, noop_tasks: int) -> tuple[float, float, list[float], float]:
    """(sweep wall s, tasks' wall s, task seconds, no-op per-task s) on a warmed LocalCluster
    of 2."""
    import distributed

    from kinteach.sweep import load_sweep_spec, run_sweep

    spec = load_sweep_spec(spec_path)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run_sweep(spec, out / "warm", scheduler=cluster.scheduler_address)  # imports, once
        shutil.rmtree(out / "warm")
        t0 = time.perf_counter()
        report = run_sweep(spec, out / "timed", scheduler=cluster.scheduler_address)
        wall = time.perf_counter() - t0
        with distributed.Client(cluster.scheduler_address) as client:
            futs = [client.submit(_noop, i, pure=False) for i in range(4)]
            client.gather(futs)  # warm
            t0 = time.perf_counter()
            ac = distributed.as_completed(
                [client.submit(_noop, i, pure=False) for i in range(4)], loop=client.loop
            )
            n = 4
            for f in ac:
                f.result()
                if n < noop_tasks:
                    ac.add(client.submit(_noop, n, pure=False))
                    n += 1
            noop = (time.perf_counter() - t0) / noop_tasks * 2
    return wall, report.tasks_wall_s, _task_s(report.results_jsonl), noop


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=8)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--noop", type=int, default=400)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="kinteach-bench-sweep-"))
    root.mkdir(parents=True, exist_ok=True)
    spec = _spec(root, args.tasks, args.duration)
    n = args.tasks
    rows = []
    shell = shell_loop(spec, root / "shell")
    rows.append(("shell loop of kinteach run", 1, shell, None))
    for jobs in (1, 2):
        wall, twall, task_s = pool(spec, root / f"pool{jobs}", jobs)
        rows.append((f"local pool --jobs {jobs}", jobs, wall, (twall * jobs - sum(task_s)) / n))
    dwall, dtwall, dtask_s, noop = dask(spec, root / "dask", args.noop)
    in_sweep = (dtwall * 2 - sum(dtask_s)) / n
    rows.append(("Dask LocalCluster, 2 workers", 2, dwall, in_sweep))
    rpm_shell = n / shell * 60
    result = {
        "tasks": n, "sim_s_per_task": args.duration, "cpus": os.cpu_count(),
        "load_1min": os.getloadavg()[0], "dask_noop_per_task_ms": noop * 1e3,
        "rows": [
            {"engine": name, "workers": w, "wall_s": wall, "runs_per_min": n / wall * 60,
             "vs_shell": (n / wall * 60) / rpm_shell, "target_vs_shell": 0.8 * w,
             "overhead_per_task_ms": None if o is None else o * 1e3}
            for name, w, wall, o in rows
        ],
    }  # fmt: skip
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(f"{n} TTC runs of {args.duration:g} s sim on the LWR; {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.2f}")  # fmt: skip
    print("| engine | workers | wall s | runs/min | x shell loop | target | overhead/task ms |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in result["rows"]:
        target = "-" if r["engine"].startswith("shell") else f">= {r['target_vs_shell']:.1f}"
        o = "-" if r["overhead_per_task_ms"] is None else f"{r['overhead_per_task_ms']:.0f}"
        print(f"| {r['engine']} | {r['workers']} | {r['wall_s']:.1f} | {r['runs_per_min']:.1f} | "
              f"{r['vs_shell']:.2f} | {target} | {o} |")  # fmt: skip
    print(f"Dask per-task overhead: no-op round trip {noop * 1e3:.1f} ms, in the sweep "
          f"{in_sweep * 1e3:.1f} ms (target < 50 ms)")  # fmt: skip


if __name__ == "__main__":
    main()
