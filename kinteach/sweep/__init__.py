"""Sweeps: many ``kinteach run`` tasks over a grid (and random draws) of run options and
teach-script fields, on a local process pool or a Dask cluster, resumable, into one table.

``load_sweep_spec(path)`` reads and checks a spec (``kinteach.sweep.spec``),
``iter_tasks(spec)`` lists its tasks lazily, each named by a hash of its inputs
(``kinteach.sweep.tasks``; teach-script fields set by ``kinteach.sweep.teach_fields``),
``run_sweep(spec, out_dir, jobs=..., scheduler=...)`` runs the
unfinished ones (``kinteach.sweep.runner``) through an engine (``kinteach.sweep.engines``:
the only module that imports Dask) and writes ``results.csv``, ``results.jsonl`` and
``summary.png`` (``kinteach.sweep.results``, ``kinteach.sweep.figure``).

Layout of a sweep's folder
--------------------------
============================== =================================================================
``results.csv``                one row per task, task order: index, id, parameters, status,
                               cause, the summary's numbers (dotted), refine.*, timing.*
``results.jsonl``              the same rows as JSON (nested summary, parameters as a table)
``summary.png``                the spec's ``[figure] metric`` over the swept parameters
``runs/<id>/run.mcap``         the task's run log (``kinteach inspect``, ``kinteach render``)
``runs/<id>/summary.json``     the run's summary (as ``kinteach run --json``)
``runs/<id>/teach.toml``       the task's teach script, when the sweep changed its fields
``runs/<id>/refined_eta*.json`` refined primitives (``refine = {eta = [...]}``)
``runs/<id>/row.json``         the task's row: written last, it marks the task finished
============================== =================================================================

Statuses: ``ok``; ``diverged`` (the run diverged, its log kept); ``error`` (bad input met only
when the task ran, e.g. a drawn value out of range); ``failed`` (an unexpected exception:
a bug, with its type in ``cause``); ``lost`` (its worker died ``ATTEMPTS`` times).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from kinteach.lazy import lazy_getattr

if TYPE_CHECKING:
    from kinteach.sweep.runner import SweepReport, run_sweep
    from kinteach.sweep.spec import load_sweep_spec
    from kinteach.sweep.tasks import iter_tasks

__all__ = ["SweepReport", "iter_tasks", "load_sweep_spec", "run_sweep"]

__getattr__ = lazy_getattr(
    __name__,
    {
        "SweepReport": "kinteach.sweep.runner",
        "iter_tasks": "kinteach.sweep.tasks",
        "load_sweep_spec": "kinteach.sweep.spec",
        "run_sweep": "kinteach.sweep.runner",
    },
)
