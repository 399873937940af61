"""Run one seed 000 experiment in its short setting and check what it wrote."""

from __future__ import annotations

import json
from pathlib import Path

from kinteach.experiments import available
from kinteach.experiments.report import write_report


def run_short(name: str, out: Path):  # noqa: ANN201 - a Report
    """Run experiment ``name`` with ``short=True`` into ``out``; write and reread its report."""
    report = available()[name].run(out, short=True)
    md, js = write_report(report, out)
    doc = json.loads(js.read_text())
    assert md.is_file() and doc["experiment"] == name
    assert doc["passed"] == report.passed
    for fig in report.figures:
        assert (out / fig).is_file() and (out / fig).stat().st_size > 1000, fig
    return report


def failed(report) -> str:  # noqa: ANN001
    return "; ".join(f"{c.name}: {c.measured:.4g} {c.unit} ({c.criterion})"
                     for c in report.claims if not c.passed)
