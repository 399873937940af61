"""b-dance (seed 001 Figs. 5-6): the retargeted dance refined in four taught tube runs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from exp_helpers_a import assert_controls_fail, assert_lineage_changes, run_short

from kinteach.primitive import load_primitive
from kinteach.primitive.frames import JUSTIN_FRAMES, frame_dims

HEIGHT_STEP_M = 0.0  # the residual never grows from one refinement to the next


@pytest.mark.slow
def test_b_dance_claims_hold(tmp_path):
    """Four taught runs by a 60 N hand working inside the tube (which the first refinement
    widens) pull the right hand to the intended face height (< 3 cm), run 2 also turns the
    torso and run 3 moves the left hand; refined with --dims of the corrected frames, the other
    frames keep their motion and tubes, tubes outside the correction windows do not shrink;
    each claim's control (eta = 0, a 250 N hand, no teacher, --dims r_hand only, no --dims,
    --window all) fails; the lineage r1..r5 is in the folder, each refined from its run log
    with the dims of its run, the residual falls at every step, and Fig. 5's snapshots are
    written."""
    report = run_short("b-dance", tmp_path)
    assert_controls_fail(report)
    assert_lineage_changes(tmp_path, "dance", 5)
    prims = [load_primitive(tmp_path / f"dance.r{i}.json") for i in range(1, 6)]
    assert all(p.dims == frame_dims(JUSTIN_FRAMES) for p in prims)
    assert [p.revision for p in prims] == [1, 2, 3, 4, 5]
    for a, b in zip(prims, prims[1:], strict=False):
        assert b.parent_sha256 == a.content_sha256
        assert b.provenance["sources"][0]["file"].endswith(".mcap")
    assert {"torso_turned", "left_hand_moved"} <= {c.name for c in report.claims}
    assert (tmp_path / "fig5_snapshots.png").is_file()
    res = np.asarray(report.series["residual_m"])
    assert np.all(np.diff(res) < HEIGHT_STEP_M), res
    for i in range(1, 5):
        assert (tmp_path / f"teach{i}.toml").is_file()
        summary = json.loads((tmp_path / f"teach{i}.json").read_text())
        assert summary["status"] == "ok"
