"""a-goal (seed 000 Fig. 3) in its short setting."""

import pytest
from exp_helpers_a import assert_controls_fail, assert_lineage_changes, run_short


@pytest.mark.slow
def test_a_goal_claims_hold_and_controls_fail(tmp_path):
    """Three taught runs and refinements bring the goal to p_bar (< 10 mm) with the motion
    before 3 s unchanged, the correction starting at the touch and no chatter; each claim's
    control fails: eta = 0 leaves the goal at p, refining every state moves the motion before
    the touch and starts the correction at 0 s, the rule without its anti-chatter design
    chatters under the same teacher (issue 14 items 1, 3, 5). Every revision, run log and
    teach script is in the folder."""
    report = run_short("a-goal", tmp_path)
    for i in (1, 2, 3):
        assert (tmp_path / f"teach{i}.mcap").is_file() and (tmp_path / f"teach{i}.toml").is_file()
    assert (tmp_path / "pick.r4.json").is_file() and (tmp_path / "final.mcap").is_file()
    assert_controls_fail(report)
    assert_lineage_changes(tmp_path, "pick", 4)
    assert {c.name for c in report.claims} >= {"correction_starts_at_touch", "no_chatter"}
    assert report.series["switching"] and all(n <= 6 for n, _ in report.series["switching"])
