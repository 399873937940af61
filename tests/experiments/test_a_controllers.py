"""a-controllers (seed 000 Fig. 6) in its short setting."""

import pytest
from exp_helpers_a import assert_controls_fail, run_short


@pytest.mark.slow
def test_a_controllers_claims_hold(tmp_path):
    """Position control is stiff, impedance yields but tracks worse, TTC tracks and yields;
    each claim's control (the other kind of controller; TTC whose switch never fires) fails;
    each controller's run log is in the folder."""
    report = run_short("a-controllers", tmp_path)
    for c in ("position", "impedance"):
        assert (tmp_path / f"{c}.mcap").is_file() and (tmp_path / f"{c}.csv").is_file()
    by = {c.name: c for c in report.claims}
    assert by["position_tracks"].passed and by["position_stiff"].passed
    assert by["impedance_yields"].passed
    assert_controls_fail(report)
