"""b-tube (seed 001 Fig. 7) in its short setting."""

import numpy as np
import pytest
from exp_helpers_a import assert_controls_fail, run_short

PAPER_TORSO_RAD = 0.05  # Fig. 7: the torso's error reaches ~0.05-0.1 rad without a tube


@pytest.mark.slow
def test_b_tube_claims_hold_and_controls_fail(tmp_path):
    """With eq. 4's radii from the learned variance the 55 N elbow push is held by the elbow's
    tube and the torso stays inside its own; without tubes (the control) the elbow and the torso
    go past them, the torso to the paper's scale; the radii in the log are the primitive's
    (finite, not set by hand), and the run logs, the primitive and the figure are written."""
    from kinteach.record import RunLog

    report = run_short("b-tube", tmp_path)
    assert_controls_fail(report)
    for name in ("hold.r1.json", "with_tube.mcap", "control_no_tubes.mcap", "fig7_tube_errors.png"):
        assert (tmp_path / name).is_file(), name
    on = RunLog.open(tmp_path / "with_tube.mcap").series("/tube", frame="torso")
    off = RunLog.open(tmp_path / "control_no_tubes.mcap").series("/tube", frame="torso")
    assert np.isfinite(on["radius_r"]).all() and np.ptp(on["radius_r"]) > 0.0  # learned
    assert np.isnan(off["radius_r"]).all()  # an infinite radius (no tube) is logged as null
    assert float(np.max(off["deviation_r"])) > PAPER_TORSO_RAD
