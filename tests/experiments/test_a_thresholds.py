"""a-thresholds (seed 000 Fig. 7) in its short setting."""

import pytest
from exp_helpers_a import assert_controls_fail, run_short


@pytest.mark.slow
def test_a_thresholds_claims_hold_and_controls_fail(tmp_path):
    """A generic push at the middle of the forearm: f_s = 5 N puts T_ic first at once and guides
    more easily but, in conflict (eq. 6 in 3-D), the EE deviates > 3 mm; f_s = 30 N keeps T_ic in
    the null space and the EE < 3 mm; f_s = 15 N switches; along the force (1-D) no f_s moves the
    EE. Each claim's control (a threshold that never fires, the other f_s, the other reading)
    fails; one run log per f_s and reading is in the folder."""
    report = run_short("a-thresholds", tmp_path)
    for fs in (5, 15, 30, 1000):
        for reading in ("full", "along_force"):
            assert (tmp_path / f"fs{fs}_{reading}.mcap").is_file()
    assert_controls_fail(report)
    # the f_s runs differ (the push is not along the self-motion any more)
    ee = {k: v["ee_deviation_m"] for k, v in report.series.items() if k.endswith("/full")}
    assert ee["5/full"] > 10 * ee["30/full"]
