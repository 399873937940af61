"""Tests of kinteach.experiments.page (docs/experiments.md)."""

from __future__ import annotations

from kinteach.experiments.page import experiments_page
from kinteach.experiments.report import Report, claim


def test_page_shows_paper_measured_and_control() -> None:
    """Each claim's row holds the paper's statement, the measured value and the control's
    value; figures are linked under the experiment's folder."""
    r = Report("a-x", "title", "seed 000 V-A", False,
               (claim("g", "goal | residual", "reaches p_bar", 0.003, "m", below=0.01,
                      control=("eta = 0", 0.17)),), ("fig.png",))  # fmt: skip
    page = experiments_page([r])
    assert "goal \\| residual" in page and "reaches p_bar" in page
    assert "0.003 m" in page and "eta = 0 | 0.17 m | yes" in page
    assert "![fig.png](experiments/a-x/fig.png)" in page
    assert "| a-x | seed 000 V-A | 1/1 hold | 1/1 | PASS |" in page
