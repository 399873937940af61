"""Run one seed 000 experiment in its short setting and check what it wrote."""

from __future__ import annotations

import json
from pathlib import Path

from kinteach.experiments import run_experiment
from kinteach.experiments.report import write_report


def run_short(name: str, out: Path):
    """Run experiment ``name`` with ``short=True`` into ``out``; write and reread its report."""
    report = run_experiment(name, out, short=True)
    md, js = write_report(report, out)
    doc = json.loads(js.read_text())
    assert md.is_file() and doc["experiment"] == name
    assert doc["passed"] == report.passed
    for run in doc["runs"].values():  # docs/design.md 3.7: each run's generation and time axis
        assert run["method"] in ("continuous", "duration") and run["time_axis"], run
    for c in doc["claims"]:  # docs/design.md 3.7: every claim carries its control
        assert set(c["control"]) == {"statement", "measured", "passed"}, c["name"]
    for fig in report.figures:
        assert (out / fig).is_file() and (out / fig).stat().st_size > 1000, fig
    return report


def failed(report) -> str:
    """The claims that fail or whose control passes, in words (an assertion message)."""
    out = []
    for c in report.claims:
        if c.discriminates:
            continue
        k = c.control
        ctrl = "no control" if k is None else f"control {k.measured:.4g} passed={k.passed}"
        out.append(f"{c.name}: {c.measured:.4g} {c.unit} ({c.criterion}), {ctrl}")
    return "; ".join(out)


def assert_controls_fail(report) -> None:
    """Every claim holds and its control (the mechanism switched off) fails the criterion."""
    assert report.claims
    assert all(c.control is not None for c in report.claims), failed(report)
    assert all(not c.control.passed for c in report.claims), failed(report)
    assert report.passed, failed(report)


REFINED_CHANGE_M = 1e-4  # a refinement must move its generated motion by more than this (m)


def assert_lineage_changes(folder: Path, stem: str, revisions: int) -> None:
    """Every refinement ``STEM.r2 .. STEM.rN`` of the experiment's lineage generates a motion
    that differs from its parent's (no refinement output equals its parent; the eta = 0
    controls, ``control_eta0.*``, are the ones that must)."""
    import numpy as np

    from kinteach.hmm import generate
    from kinteach.primitive import load_primitive

    prims = [load_primitive(folder / f"{stem}.r{i}.json") for i in range(1, revisions + 1)]
    for a, b in zip(prims, prims[1:], strict=False):
        assert b.content_sha256 != a.content_sha256
        ga, gb = generate(a.model), generate(b.model)
        n = min(len(ga.t), len(gb.t))
        assert np.abs(gb.mean[:n] - ga.mean[:n]).max() > REFINED_CHANGE_M, (stem, b.revision)
