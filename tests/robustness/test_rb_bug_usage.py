"""Regression: click usage errors (a folder or missing file given to a command, an unknown
option) printed three to four lines (usage, hint, error); the contract is one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from kinteach.cli.main import cli


@pytest.mark.parametrize("case", ["folder", "unknown option", "missing argument", "nested"])
def test_usage_error_is_one_line(tmp_path: Path, case: str) -> None:
    """Exit 2 and exactly one stderr line starting 'kinteach: error:'."""
    args = {
        "folder": ["learn", str(tmp_path), "-o", str(tmp_path / "p.json")],
        "unknown option": ["show", "p.json", "--bogus"],
        "missing argument": ["generate"],
        "nested": ["experiment", "run"],
    }[case]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("kinteach: error: "), res.stderr
    if case == "folder":
        assert str(tmp_path) in lines[0]
