"""a-batch (seed 000 Fig. 2) in its short setting."""

import pytest
from exp_helpers_a import failed, run_short


@pytest.mark.slow
def test_a_batch_claims_hold(tmp_path):
    """Learning 7 states from 5 demos meets every Fig. 2 claim and writes the primitive, the
    generated CSV and the figure."""
    report = run_short("a-batch", tmp_path)
    assert report.passed, failed(report)
    assert (tmp_path / "pick.r1.json").is_file() and (tmp_path / "pick.r1.csv").is_file()
    assert len(report.claims) == 5
