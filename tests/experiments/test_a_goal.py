"""a-goal (seed 000 Fig. 3) in its short setting."""

import pytest
from exp_helpers_a import failed, run_short


@pytest.mark.slow
def test_a_goal_claims_hold(tmp_path):
    """Three taught runs and refinements bring the goal to p_bar (< 10 mm) with the motion
    before 3 s unchanged; every revision, run log and teach script is in the folder."""
    report = run_short("a-goal", tmp_path)
    for i in (1, 2, 3):
        assert (tmp_path / f"teach{i}.mcap").is_file() and (tmp_path / f"teach{i}.toml").is_file()
    assert (tmp_path / "pick.r4.json").is_file() and (tmp_path / "final.mcap").is_file()
    assert report.passed, failed(report)
