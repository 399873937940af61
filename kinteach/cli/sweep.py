"""``kinteach sweep``: many runs over a grid of run options and teach-script fields."""

from __future__ import annotations

import os
import sys
from typing import Any

import click

from kinteach.cli.options import emit_json, folder_output_option, json_option, say


@click.command()
@click.argument("spec", type=click.Path(dir_okay=False))
@folder_output_option("Folder of the sweep's results (created; a rerun resumes it).", "output")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Local worker processes (default: the CPU count).")  # fmt: skip
@click.option("--scheduler", metavar="tcp://HOST:PORT", default=None,
              help="Run the tasks on this Dask scheduler (needs kinteach[cluster]).")  # fmt: skip
@json_option
def sweep(spec, output, jobs, scheduler, as_json):
    """Run every task of SPEC (a TOML grid over `kinteach run` options and teach-script
    fields) into OUTPUT: results.csv, results.jsonl, summary.png and runs/<id>/ per task.

    Tasks are named by a hash of their inputs: run the same command again after a crash and
    only unfinished tasks run (the summary counts the others as skipped). A diverged or
    failed task is a row with its status; the sweep goes on.

    \b
    Example:
      kinteach sweep examples/sweep.toml -o out/sweep --jobs 2 --json
      dask scheduler --port 8786 &  dask worker tcp://127.0.0.1:8786 --nworkers 2 --nthreads 1 &
      kinteach sweep examples/sweep.toml -o out/sweep --scheduler tcp://127.0.0.1:8786 \
          # illustrative: needs the scheduler above
    """
    from kinteach.sweep import load_sweep_spec, run_sweep

    s = load_sweep_spec(spec)
    with _progress(s.n_tasks) as progress:
        report = run_sweep(s, output, jobs=jobs, scheduler=scheduler, progress=progress)
    if as_json:
        emit_json(report.as_dict())
    else:
        states = ", ".join(f"{n} {k}" for k, n in sorted(report.statuses.items()))
        say(f"sweep {s.name}: {report.tasks} tasks ({report.ran} ran, {report.skipped} skipped; "
            f"{states}) in {report.wall_s:.1f} s; table {report.results_csv}")  # fmt: skip


class _progress:  # noqa: N801 - used as a context manager function
    """A rich progress bar on a terminal (none when stderr is not one, or CI is set)."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.bar: Any = None  # a rich Progress while entered

    def __enter__(self):
        if not sys.stderr.isatty() or os.environ.get("CI"):
            return None
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

        bar = self.bar = Progress(BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                                  console=Console(stderr=True), transient=True)  # fmt: skip
        bar.__enter__()
        task = bar.add_task("sweep", total=self.total)
        return lambda done, total: bar.update(task, completed=done)

    def __exit__(self, *exc: Any) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)
