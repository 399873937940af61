"""a-elbow (seed 000 Figs. 4-5) in its short setting."""

import pytest
from exp_helpers_a import failed, run_short


@pytest.mark.slow
def test_a_elbow_claims_hold(tmp_path):
    """The elbow taught three times clears the ball with the EE task intact; the null-space
    primitive's lineage and every run log are in the folder."""
    report = run_short("a-elbow", tmp_path)
    for r in (1, 2, 3):
        assert (tmp_path / f"elbow.r{r}.json").is_file()
    assert (tmp_path / "final.mcap").is_file()
    assert report.passed, failed(report)
