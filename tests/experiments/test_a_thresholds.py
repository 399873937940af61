"""a-thresholds (seed 000 Fig. 7) in its short setting."""

import pytest
from exp_helpers_a import failed, run_short


@pytest.mark.slow
def test_a_thresholds_claims_hold(tmp_path):
    """f_s = 5 N puts T_ic first at once, f_s = 30 N keeps it in the null space, f_s = 15 N
    switches; one run log per f_s is in the folder."""
    report = run_short("a-thresholds", tmp_path)
    for fs in (5, 30, 15):
        assert (tmp_path / f"fs{fs}.mcap").is_file()
    assert report.passed, failed(report)
