"""Experiment reports: claims with the paper's value, the measured value, pass/fail and a control.

Every claim carries a **control** (docs/design.md 3.7): the same criterion measured on a run (or a
refinement) with the claim's mechanism switched off -- no refinement (eta = 0), no correction
window, no tube, a threshold that never fires, another controller. The control must *fail*
the criterion; a claim whose control also passes does not test its mechanism, and the report
does not pass (:attr:`Report.passed`).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from kinteach.fileio import atomic_write


@dataclass(frozen=True, slots=True)
class Control:
    """The claim's criterion on a run with its mechanism switched off.

    Attributes:
        statement: what was switched off, in words (``"eta = 0: no refinement"``).
        measured: the same quantity as the claim's ``measured``, same unit.
        passed: whether it meets the claim's criterion (it must not).
    """

    statement: str
    measured: float
    passed: bool


@dataclass(frozen=True, slots=True)
class Claim:
    """One checked statement of a paper.

    Attributes:
        name: short identifier (``goal_residual_after_3``).
        statement: the claim in words, with its source (``seed 000 V-A, Fig. 3``).
        paper: the paper's value or bound, as text (``"< 10 mm"``, ``"reaches p_bar"``).
        measured: the measured number.
        unit: unit of ``measured``.
        passed: whether the measurement meets the claim's criterion.
        criterion: the criterion checked, as text (``"measured < 0.010"``).
        control: the same criterion with the claim's mechanism switched off (must fail).
    """

    name: str
    statement: str
    paper: str
    measured: float
    unit: str
    passed: bool
    criterion: str
    control: Control | None = None

    @property
    def discriminates(self) -> bool:
        """The claim holds and its control fails (a claim without a control does not count)."""
        return self.passed and self.control is not None and not self.control.passed


@dataclass(frozen=True, slots=True)
class Report:
    """An experiment's result: its claims, figures (paths relative to the report) and notes."""

    experiment: str
    title: str
    paper: str
    short: bool
    claims: tuple[Claim, ...]
    figures: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    series: dict = field(default_factory=dict)
    runs: dict = field(default_factory=dict)
    """Per run log of the folder: ``{"method": generation, "time_axis": {frame: axis}}``
    (:func:`kinteach.experiments.common.run_generation`)."""

    @property
    def passed(self) -> bool:
        """Every claim holds and every claim's control fails."""
        return all(c.discriminates for c in self.claims)


def experiment_report(
    module: str,
    short: bool,
    claims: Sequence[Claim],
    figures: Sequence[str],
    notes: Sequence[str],
    *,
    cpu_s: float | None = None,
    series: dict | None = None,
) -> Report:
    """The ``Report`` of the experiment module named ``module`` (its ``NAME``, ``TITLE`` and
    ``PAPER``; an experiment passes ``__name__``), ``notes`` closed by the line
    ``cpu {cpu_s:.1f} s`` when ``cpu_s`` [s] is given."""
    m = sys.modules[module]
    tail = () if cpu_s is None else (f"cpu {cpu_s:.1f} s",)
    return Report(m.NAME, m.TITLE, m.PAPER, short, tuple(claims), tuple(figures),
                  (*notes, *tail), dict(series or {}))  # fmt: skip


def claim(
    name: str,
    statement: str,
    paper: str,
    measured: float,
    unit: str,
    *,
    below: float | None = None,
    above: float | None = None,
    control: tuple[str, float] | None = None,
) -> Claim:
    """A claim checked as ``measured < below`` and/or ``measured > above``; ``control`` is
    ``(statement, measured)`` of the run with the mechanism off, checked the same way."""

    def meets(v: float) -> bool:
        ok = not math.isnan(v)
        if below is not None:
            ok &= v < below
        if above is not None:
            ok &= v > above
        return bool(ok)

    parts = []
    if below is not None:
        parts.append(f"measured < {below:g} {unit}")
    if above is not None:
        parts.append(f"measured > {above:g} {unit}")
    ctrl = None
    if control is not None:
        ctrl = Control(control[0], float(control[1]), meets(float(control[1])))
    return Claim(name, statement, paper, float(measured), unit, meets(float(measured)),
                 " and ".join(parts), ctrl)  # fmt: skip


def report_markdown(r: Report) -> str:
    """The report as a markdown page."""
    lines = [
        f"# {r.experiment}: {r.title}",
        "",
        f"Paper: {r.paper}  ",
        f"Setting: {'short (CI)' if r.short else 'full'}  ",
        f"Result: {'PASS' if r.passed else 'FAIL'}",
        "",
        "| claim | paper | measured | criterion | pass | control (mechanism off) | "
        "control measured | control fails |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in r.claims:
        k = c.control
        ctrl = (
            f"{k.statement} | {k.measured:.4g} {c.unit} | {'no (!)' if k.passed else 'yes'}"
            if k is not None
            else "none | - | NO CONTROL"
        )
        lines.append(
            f"| {c.statement} | {c.paper} | {c.measured:.4g} {c.unit} | {c.criterion} | "
            f"{'yes' if c.passed else 'NO'} | {ctrl} |"
        )
    if r.runs:
        lines += ["", "## Runs", "", "| run | generation | time axis |", "| --- | --- | --- |"]
        lines += [f"| {n} | {g['method']} | "
                  + ", ".join(f"{f}: {a}" for f, a in g["time_axis"].items()) + " |"
                  for n, g in r.runs.items()]  # fmt: skip
    if r.figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in r.figures]
    if r.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in r.notes]
    return "\n".join(lines) + "\n"


def report_document(r: Report) -> dict:
    """The report as the JSON document of docs/design.md 3.7 (``report.json``, ``--json``)."""
    doc = asdict(r)
    doc["passed"] = r.passed
    for c, d in zip(r.claims, doc["claims"], strict=True):
        d["discriminates"] = c.discriminates
    return doc


def write_report(r: Report, out_dir: Path, *, force: bool = True) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.json`` into ``out_dir``; return their paths."""
    md, js = out_dir / "report.md", out_dir / "report.json"
    doc = report_document(r)
    atomic_write(md, report_markdown(r), force=force)
    atomic_write(js, json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n", force=force)
    return md, js


def claims_table(claims: Sequence[Claim]) -> list[list[str]]:
    """Rows for a terminal table."""
    return [
        [
            c.name,
            c.paper,
            f"{c.measured:.4g} {c.unit}",
            "pass" if c.passed else "FAIL",
            "-" if c.control is None else f"{c.control.measured:.4g} {c.unit}",
            "-" if c.control is None else ("fails" if not c.control.passed else "PASSES"),
        ]
        for c in claims
    ]
