"""Robustness tests: the generated-table hook and shared fixtures.

With ``KINTEACH_WRITE_ROBUSTNESS_DOC=1`` the session writes ``docs/robustness.md`` from the
cases the tests recorded (``rb_helpers.record``) plus the known bugs (strict xfails).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import rb_helpers

DOC = Path(__file__).resolve().parents[2] / "docs" / "robustness.md"
_XFAILS: list[tuple[str, str]] = []
_OUTCOMES: dict[str, str] = {}


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Remember every robustness test's outcome and the reasons of expected failures."""
    if "robustness" not in report.nodeid:
        return
    if report.when == "call" or (report.when == "setup" and report.outcome != "passed"):
        if hasattr(report, "wasxfail"):
            _XFAILS.append((report.nodeid.split("::")[-1], report.wasxfail))
            _OUTCOMES[report.nodeid] = "xfail"
        else:
            _OUTCOMES[report.nodeid] = report.outcome


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Write docs/robustness.md when asked to."""
    if os.environ.get("KINTEACH_WRITE_ROBUSTNESS_DOC") != "1" or not rb_helpers.RESULTS:
        return
    rb_helpers.write_markdown(DOC)
    with DOC.open("a", encoding="utf-8") as f:
        counts: dict[str, int] = {}
        for o in _OUTCOMES.values():
            counts[o] = counts.get(o, 0) + 1
        f.write("## Tests of this run\n\n")
        f.write(", ".join(f"{n} {o}" for o, n in sorted(counts.items())) + ".\n\n")
        if _XFAILS:
            f.write("## Known bugs (strict xfail, in files owned elsewhere)\n\n")
            f.write("| test | reason |\n| --- | --- |\n")
            for name, reason in sorted(set(_XFAILS)):
                f.write(f"| `{name}` | {reason.replace('|', '/')} |\n")
            f.write("\n")


@pytest.fixture(scope="session")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Valid seed files of every format, built once (small, so each case is cheap)."""
    import seed_files

    return seed_files.build(tmp_path_factory.mktemp("seeds"))
