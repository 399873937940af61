"""``run_sweep``: a spec's tasks through an engine, rows kept per task, the table at the end.

Resumable: a task whose ``runs/<id>/row.json`` exists is skipped (counted in ``skipped``); a
sweep killed at any point left every finished task's row, and nothing else counts as done.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kinteach.errors import InputError
from kinteach.sweep.results import ROW_FILE, read_row, write_results, write_row
from kinteach.sweep.spec import SweepSpec
from kinteach.sweep.tasks import iter_tasks

Progress = Callable[[int, int], None]  # (tasks finished or skipped, total)


@dataclass(frozen=True, slots=True)
class SweepReport:
    """What a sweep did: task counts by status, what it skipped (done before) and ran, where
    the results are, and how long it took (wall clock: ``wall_s`` in all, ``tasks_wall_s``
    from the first task submitted to the last result, without writing the table)."""

    tasks: int
    ran: int
    skipped: int
    statuses: dict[str, int] = field(default_factory=dict)
    results_csv: str = ""
    results_jsonl: str = ""
    figure: str = ""
    engine: str = "local"
    workers: int = 1
    wall_s: float = 0.0
    tasks_wall_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "tasks": self.tasks, "ran": self.ran, "skipped": self.skipped,
            "statuses": dict(sorted(self.statuses.items())), "results_csv": self.results_csv,
            "results_jsonl": self.results_jsonl, "figure": self.figure, "engine": self.engine,
            "workers": self.workers, "wall_s": self.wall_s, "tasks_wall_s": self.tasks_wall_s,
        }  # fmt: skip


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
) -> SweepReport:
    """Run every unfinished task of ``spec`` into ``out_dir`` and write its results.

    Args:
        jobs: local worker processes (default: the CPU count); ignored with ``scheduler``.
        scheduler: a Dask scheduler address (``tcp://HOST:PORT``): the tasks run there. Its
            workers must see ``out_dir`` and the spec's files at the same paths (a shared file
            system), as the local pool does.
        progress: called as ``progress(done, total)`` after each task.
    """
    from kinteach.sweep import engines

    t0 = time.perf_counter()
    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise InputError("is not a folder; give a folder for the sweep's results", path=out)
    runs = out / "runs"
    created = not out.exists()
    try:
        runs.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create: {e.strerror or e}", path=runs) from None
    if jobs is not None and jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {jobs}")
    total = spec.n_tasks
    counts = {"skipped": 0, "ran": 0}

    def todo() -> Iterator[dict[str, Any]]:
        done = 0
        for task in iter_tasks(spec):
            if read_row(runs / task.id / ROW_FILE) is not None:
                counts["skipped"] += 1
                done += 1
                if progress is not None:
                    progress(counts["skipped"] + counts["ran"], total)
                continue
            yield task.payload(str(runs))

    if scheduler is not None:
        stream, engine, workers = engines.run_dask(todo(), scheduler), "dask", 0
    else:
        workers = jobs or engines.default_jobs()
        stream, engine = engines.run_local(todo(), workers), "local"
    t_tasks = time.perf_counter()
    try:
        for payload, row in stream:
            write_row(runs / payload["id"] / ROW_FILE, {**row, "params": payload["params"]})
            counts["ran"] += 1
            if progress is not None:
                progress(counts["skipped"] + counts["ran"], total)
    except InputError:  # e.g. no scheduler at the address: leave no empty folder behind
        if created and not any(runs.iterdir()):
            runs.rmdir()
            out.rmdir()
        raise

    tasks_wall = time.perf_counter() - t_tasks

    def rows() -> Iterator[dict[str, Any]]:
        for task in iter_tasks(spec):
            row = read_row(runs / task.id / ROW_FILE)
            if row is None:
                raise InputError(f"task {task.index} ({task.id}) has no result", path=runs)
            yield row

    statuses = Counter(r["status"] for r in rows())
    csv_path, jsonl_path = write_results(out, rows, spec.parameters)
    from kinteach.sweep.figure import write_figure

    fig = write_figure(out / "summary.png", rows(), spec.grid, spec.metric, spec.name)
    return SweepReport(
        tasks=total, ran=counts["ran"], skipped=counts["skipped"], statuses=dict(statuses),
        results_csv=str(csv_path), results_jsonl=str(jsonl_path), figure=str(fig),
        engine=engine, workers=workers, wall_s=time.perf_counter() - t0, tasks_wall_s=tasks_wall,
    )  # fmt: skip
