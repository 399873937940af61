"""``kinteach render`` through the CLI: a PNG strip with --snapshots, exit 2 on bad options."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from kinteach.cli.main import cli


def invoke(*args: object):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    """A 0.3 s impedance run of the shipped pick primitive (no teacher)."""
    from kinteach.resources import data_dir

    d = tmp_path_factory.mktemp("render_cli")
    res = invoke(
        "run",
        "--robot",
        "lwr4",
        "--primitive",
        data_dir("primitives") / "pick.json",
        "--controller",
        "impedance",
        "--duration",
        "0.3",
        "-o",
        d / "run.mcap",
    )
    assert res.exit_code == 0, res.output
    return d / "run.mcap"


def test_snapshots_write_a_png_strip(run_log, tmp_path) -> None:
    """--snapshots 0,0.2 with -o .png writes one strip of 2 frames; --json says so."""
    from PIL import Image

    out = tmp_path / "s.png"
    res = invoke("render", run_log, "-o", out, "--snapshots", "0,0.2", "--size", "64x48", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["frames"] == 2
    assert Image.open(out).size == (2 * 64 + 4, 48 + 28)


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (("-o", "x.mp4", "--snapshots", "0.1"), "--snapshots"),
        (("-o", "x.mp4", "--size", "640"), "--size"),
        (("-o", "x.mp4", "--camera", "1,2"), "--camera"),
        (("-o", "x.avi"), ".mp4"),
        (("-o", "x.mp4", "--fps", "0"), "--fps"),
    ],
)
def test_bad_options_exit_2_with_one_line(run_log, tmp_path, extra, word) -> None:
    """Each bad option exits 2 with one line naming it, and writes nothing."""
    extra = tuple(str(tmp_path / e) if e.startswith("x.") else e for e in extra)
    res = invoke("render", run_log, *extra)
    assert res.exit_code == 2
    assert word in res.output and len(res.output.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
