"""b-tube (seed 001 Fig. 7) in its short setting."""

import numpy as np
import pytest
from exp_helpers_a import failed, run_short

TORSO_RATIO_MIN = 1.5  # b_tube.MORE_FACTOR: the claim's own bound, checked again from the data


@pytest.mark.slow
def test_b_tube_claims_hold(tmp_path):
    """The 55 N elbow push keeps every Fig. 7 component near its tube border with the tubes,
    the torso deviates more than 1.5x as much without its tube, and the run logs, the
    primitive, the figure and the report are written."""
    from kinteach.experiments.b_tube import RADII
    from kinteach.record import RunLog

    report = run_short("b-tube", tmp_path)
    assert report.passed, failed(report)
    for name in ("hold.r1.json", "with_tube.mcap", "without_tube.mcap", "fig7_tube_errors.png"):
        assert (tmp_path / name).is_file(), name
    # the claim's numbers, recomputed from the logs
    dev = {}
    for run in ("with_tube", "without_tube"):
        log = RunLog.open(tmp_path / f"{run}.mcap")
        dev[run] = float(log.series("/tube", frame="torso")["deviation_r"].max())
        radius = log.series("/tube", frame="torso")["radius_r"]
        if run == "with_tube":
            assert (radius == RADII["torso"][1]).all()
        else:  # an infinite radius (no tube) is logged as null
            assert np.isnan(radius).all()
    assert dev["without_tube"] > TORSO_RATIO_MIN * dev["with_tube"]
    assert dev["with_tube"] > RADII["torso"][1]  # pushed to the wall
