"""``kinteach experiment``: list and run the papers' experiments."""

from __future__ import annotations

import click

from kinteach.cli.options import emit_json, folder_output_option, json_option, say


@click.group()
def experiment():
    """Reproduce the papers' experiments, each with a report of claims (paper vs measured).

    \b
    Example:
      kinteach experiment list
      kinteach experiment run a-goal -o out/a-goal
    """


@experiment.command("list")
@json_option
def list_cmd(as_json):
    """List the experiments.

    \b
    Example:
      kinteach experiment list
      kinteach experiment list --json
    """
    from kinteach.experiments import available

    rows = {name: {"title": m.TITLE, "paper": m.PAPER} for name, m in available().items()}
    if as_json:
        emit_json(rows)
        return
    for name, row in rows.items():
        click.echo(f"{name:14s} {row['title']}  ({row['paper']})")


@experiment.command("run")
@click.argument("name")
@folder_output_option("Folder for the report (report.md, report.json) and figures.")
@click.option("--short", is_flag=True, help="The shortened setting CI runs (same claims).")
@click.option("--force", is_flag=True, help="Write into an existing, non-empty folder.")
@json_option
def run_cmd(name, out_dir, short, force, as_json):
    """Run experiment NAME and write its report; exit 4 if a claim fails.

    \b
    Example:
      kinteach experiment run a-goal -o out/a-goal
    """
    from pathlib import Path

    from kinteach.errors import GateError, InputError
    from kinteach.experiments import available, run_experiment
    from kinteach.experiments.report import write_report

    exps = available()
    if name not in exps:
        raise InputError(f"unknown experiment {name!r}; available: {', '.join(exps)}")
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not force:
        raise InputError("folder exists and is not empty; pass --force to write into it", path=out)
    out.mkdir(parents=True, exist_ok=True)
    report = run_experiment(name, out, short=short)
    md, _ = write_report(report, out)
    if as_json:
        from kinteach.experiments.report import report_document

        emit_json(report_document(report))
    for c in report.claims:
        k = c.control
        ctrl = (
            "no control"
            if k is None
            else (f"control {k.measured:.4g} {c.unit} {'fails' if not k.passed else 'PASSES (!)'}")
        )
        say(
            f"  {'pass' if c.passed else 'FAIL'}  {c.name}: paper {c.paper}, measured "
            f"{c.measured:.4g} {c.unit}; {ctrl}"
        )
    say(f"{name}: {'PASS' if report.passed else 'FAIL'} -> {md}")
    if not report.passed:
        raise GateError(
            f"experiment {name}: {sum(not c.discriminates for c in report.claims)} claim(s) "
            "failed or their control passed"
        )
