"""Experiment reports: claims with the paper's value, the measured value and pass/fail."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from kinteach.fileio import atomic_write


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
    """

    name: str
    statement: str
    paper: str
    measured: float
    unit: str
    passed: bool
    criterion: str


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

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.claims)


def claim(
    name: str,
    statement: str,
    paper: str,
    measured: float,
    unit: str,
    *,
    below: float | None = None,
    above: float | None = None,
) -> Claim:
    """A claim checked as ``measured < below`` and/or ``measured > above``."""
    ok = True
    parts = []
    if below is not None:
        ok &= measured < below
        parts.append(f"measured < {below:g} {unit}")
    if above is not None:
        ok &= measured > above
        parts.append(f"measured > {above:g} {unit}")
    return Claim(name, statement, paper, float(measured), unit, bool(ok), " and ".join(parts))


def report_markdown(r: Report) -> str:
    """The report as a markdown page."""
    lines = [
        f"# {r.experiment}: {r.title}",
        "",
        f"Paper: {r.paper}  ",
        f"Setting: {'short (CI)' if r.short else 'full'}  ",
        f"Result: {'PASS' if r.passed else 'FAIL'}",
        "",
        "| claim | paper | measured | criterion | pass |",
        "| --- | --- | --- | --- | --- |",
    ]
    for c in r.claims:
        lines.append(
            f"| {c.statement} | {c.paper} | {c.measured:.4g} {c.unit} | {c.criterion} | "
            f"{'yes' if c.passed else 'NO'} |"
        )
    if r.figures:
        lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in r.figures]
    if r.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in r.notes]
    return "\n".join(lines) + "\n"


def write_report(r: Report, out_dir: Path, *, force: bool = True) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.json`` into ``out_dir``; return their paths."""
    md, js = out_dir / "report.md", out_dir / "report.json"
    doc = asdict(r)
    doc["passed"] = r.passed
    atomic_write(md, report_markdown(r), force=force)
    atomic_write(js, json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n", force=force)
    return md, js


def claims_table(claims: Sequence[Claim]) -> list[list[str]]:
    """Rows for a terminal table."""
    return [
        [c.name, c.paper, f"{c.measured:.4g} {c.unit}", "pass" if c.passed else "FAIL"]
        for c in claims
    ]
