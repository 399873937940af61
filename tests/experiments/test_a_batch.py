"""a-batch (seed 000 Fig. 2) in its short setting."""

import pytest
from exp_helpers_a import assert_controls_fail, failed, run_short


@pytest.mark.slow
def test_a_batch_claims_hold(tmp_path):
    """Learning 7 states from 5 demos meets every Fig. 2 claim and writes the primitive, the
    generated CSV and the figure."""
    report = run_short("a-batch", tmp_path)
    assert report.passed, failed(report)
    assert (tmp_path / "pick.r1.json").is_file() and (tmp_path / "pick.r1.csv").is_file()
    assert len(report.claims) == 5
    assert_controls_fail(report)


@pytest.mark.slow
def test_a_batch_uses_and_reports_the_papers_settings(tmp_path):
    """The reproduction learns on raw time with eq. 1 as printed (seed 000 did) and its report
    says so (issue 12 item 6)."""
    from kinteach.experiments.common import PAPER_NOTE
    from kinteach.primitive import load_primitive

    report = run_short("a-batch", tmp_path)
    prim = load_primitive(tmp_path / "pick.r1.json")
    assert prim.provenance["time"]["mode"] == "raw" and prim.model.blend == "eq1"
    assert PAPER_NOTE in report.notes
