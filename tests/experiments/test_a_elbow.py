"""a-elbow (seed 000 Figs. 4-5) in its short setting."""

import pytest
from exp_helpers_a import assert_controls_fail, assert_lineage_changes, run_short


@pytest.mark.slow
def test_a_elbow_claims_hold(tmp_path):
    """The elbow taught three times clears the ball that the untaught run hits, with the EE task
    intact and the motion before the touch unchanged; every refinement changes the elbow
    primitive; each claim's control (eta = 0, no null-space primitive, T_ic first, no window)
    fails. The null-space primitive's lineage and every run log are in the folder."""
    report = run_short("a-elbow", tmp_path)
    for r in (1, 2, 3):
        assert (tmp_path / f"elbow.r{r}.json").is_file()
    assert (tmp_path / "final.mcap").is_file()
    assert_controls_fail(report)
    assert_lineage_changes(tmp_path, "elbow", 3)
    assert report.series["clearance_before_m"] < 0.0  # the obstacle is actually hit
