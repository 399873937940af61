"""``kinteach robots list`` and ``run --package-dir``."""

from __future__ import annotations

import json

from click.testing import CliRunner

from kinteach.cli.main import cli
from kinteach.robot.catalog import CATALOG, package_root


def test_robots_list_json() -> None:
    """--json lists the shipped robots with their DoF and frames, and every named robot of the
    catalog (available exactly when example-robot-data is installed)."""
    r = CliRunner().invoke(cli, ["robots", "list", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    by = {e["name"]: e for e in doc["robots"]}
    assert by["lwr4"]["dof"] == 7 and by["lwr4"]["frames"]["ee"] == "flange"
    assert by["lwr4"]["source"] == "shipped"
    for named in CATALOG:
        assert by[named.name]["available"] == (package_root() is not None)
        if by[named.name]["available"]:
            assert {"ee", "elbow"} <= set(by[named.name]["frames"])


def test_package_dir_needs_name_and_dir() -> None:
    """--package-dir without NAME=DIR is a usage error (exit 2) naming the flag."""
    r = CliRunner().invoke(
        cli, ["run", "--robot", "lwr4", "--primitive", "p.json", "--controller", "position",
              "--package-dir", "nodir", "-o", "x.mcap"],
    )  # fmt: skip
    assert r.exit_code == 2 and "--package-dir expects NAME=DIR" in r.output
