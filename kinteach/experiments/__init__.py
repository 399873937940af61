"""The papers' experiments as runnable, checked procedures.

Each experiment is a module with ``NAME``, ``TITLE``, ``PAPER`` (which figure or claim of which
seed) and ``run(out_dir: Path, *, short: bool) -> Report``. ``short`` is the shortened setting CI
runs (fewer iterations or a shorter simulation, same claims); the full setting is what a user
runs by hand. A report holds every claim with the paper's value, the measured value and
pass/fail; ``kinteach.experiments.report`` writes it as markdown and JSON beside the figures.
Experiments use the same library calls and files as the CLI.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType
from typing import Any

# name -> module; imported only when listed or run.
EXPERIMENTS: dict[str, str] = {
    "a-batch": "kinteach.experiments.a_batch",
    "a-goal": "kinteach.experiments.a_goal",
    "a-elbow": "kinteach.experiments.a_elbow",
    "a-thresholds": "kinteach.experiments.a_thresholds",
    "a-controllers": "kinteach.experiments.a_controllers",
    "b-tube": "kinteach.experiments.b_tube",
    "b-dance": "kinteach.experiments.b_dance",
}


def available() -> dict[str, ModuleType]:
    """The experiments whose modules exist, by name."""
    out = {}
    for name, module in EXPERIMENTS.items():
        try:
            out[name] = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:
                raise
    return out


def run_experiment(name: str, out_dir: Path, *, short: bool) -> Any:
    """Run experiment ``name`` into ``out_dir``; its ``Report`` with ``runs``: the generation
    method and time axes of every run it logged (``common.run_generation``)."""
    from dataclasses import replace

    from kinteach.experiments.common import run_generation

    report = available()[name].run(out_dir, short=short)
    return replace(report, runs=run_generation(out_dir))
