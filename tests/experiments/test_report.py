"""Tests of kinteach.experiments.report: claims with controls (docs/design.md 3.7)."""

from __future__ import annotations

import json

from kinteach.experiments.report import Report, claim, report_markdown, write_report


def _report(*claims) -> Report:
    return Report("x-test", "a test", "seed 000 V", True, tuple(claims))


def test_control_is_checked_with_the_claims_criterion() -> None:
    """The control's measured value is judged by the claim's own criterion."""
    c = claim("a", "s", "p", 0.001, "m", below=0.01, control=("eta = 0", 0.2))
    assert c.passed and c.control is not None and not c.control.passed and c.discriminates
    c2 = claim("b", "s", "p", 0.5, "", above=0.1, below=1.0, control=("off", 0.7))
    assert c2.passed and c2.control.passed and not c2.discriminates


def test_a_report_passes_only_when_every_control_fails() -> None:
    """A claim whose control also passes, or that has no control, fails the report."""
    good = claim("a", "s", "p", 0.001, "m", below=0.01, control=("off", 0.2))
    weak = claim("b", "s", "p", 0.001, "m", below=0.01, control=("off", 0.002))
    bare = claim("c", "s", "p", 0.001, "m", below=0.01)
    assert _report(good).passed
    assert not _report(good, weak).passed
    assert not _report(good, bare).passed


def test_report_json_and_markdown_carry_the_control(tmp_path) -> None:
    """report.json gives each claim a control {statement, measured, passed}; report.md shows
    the control's column beside the claim's."""
    r = _report(claim("a", "the goal", "p", 0.001, "m", below=0.01, control=("eta = 0", 0.2)))
    md, js = write_report(r, tmp_path)
    doc = json.loads(js.read_text())
    assert doc["claims"][0]["control"] == {"statement": "eta = 0", "measured": 0.2, "passed": False}
    assert doc["passed"] is True and doc["claims"][0]["discriminates"] is True
    text = report_markdown(r)
    assert "control (mechanism off)" in text and "eta = 0" in text and "0.2 m" in text
    assert md.read_text() == text


def test_nan_never_passes() -> None:
    """A NaN measurement meets no criterion (a claim cannot pass on a missing number)."""
    assert not claim("a", "s", "p", float("nan"), "m", below=1.0).passed


def test_runs_generation_in_json_and_markdown(tmp_path) -> None:
    """report.json's ``runs`` gives each run's generation method and time axes; report.md
    lists them in a table."""
    from dataclasses import replace

    runs = {"teach1": {"method": "duration", "time_axis": {"ee": "raw"}}}
    r = replace(_report(claim("a", "s", "p", 0.0, "m", below=1.0, control=("off", 2.0))),
                runs=runs)  # fmt: skip
    _, js = write_report(r, tmp_path)
    assert json.loads(js.read_text())["runs"] == runs
    assert "| teach1 | duration | ee: raw |" in report_markdown(r)


def test_experiment_report_reads_the_module_header_and_closes_notes_with_cpu() -> None:
    """``experiment_report(__name__, ...)`` takes NAME, TITLE and PAPER of the named module and
    ends the notes with the CPU line only when a CPU time is given."""
    from kinteach.experiments import b_tube
    from kinteach.experiments.report import experiment_report

    c = claim("a", "s", "p", 0.001, "m", below=0.01, control=("off", 0.2))
    r = experiment_report(b_tube.__name__, True, [c], ["f.png"], ["n1"], cpu_s=12.34,
                          series={"k": 1})  # fmt: skip
    assert (r.experiment, r.title, r.paper) == (b_tube.NAME, b_tube.TITLE, b_tube.PAPER)
    assert r.claims == (c,) and r.figures == ("f.png",) and r.series == {"k": 1}
    assert r.notes == ("n1", "cpu 12.3 s")
    assert experiment_report(b_tube.__name__, False, [c], [], ["n1"]).notes == ("n1",)
