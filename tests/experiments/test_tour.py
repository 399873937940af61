"""The README tour's taught run (``teach/new_goal.toml``) teaches a new goal (issue 14 item 5)."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.experiments.common import NEW_GOAL, pick_demo_paths, run_logged, shipped

SHARE_LEFT = 0.4  # one refine --eta 0.7 leaves at most this share of the goal's distance
MAX_TRANSITIONS = 6  # "at most a few" (kinteach.experiments.chatter)


@pytest.mark.slow
def test_tour_new_goal_teaches_a_new_goal(tmp_path):
    """learn (defaults) -> run with teach/new_goal.toml -> refine --eta 0.7 moves the generated
    goal most of the way to p_bar with no dip below the table (z >= 0), and the taught run
    switches TTC's priorities at most a few times and ends at p_bar (within 5 mm)."""
    from kinteach.demo.readers import read_demo
    from kinteach.hmm import generate
    from kinteach.primitive import save_primitive
    from kinteach.primitive.ops import learn_primitive, refine_primitive
    from kinteach.record import read_run_demo

    prim, _ = learn_primitive([read_demo(p) for p in pick_demo_paths()], n_states=7)
    save_primitive(prim, tmp_path / "pick.json")
    r = run_logged(
        tmp_path,
        "r1",
        primitive=tmp_path / "pick.json",
        controller="ttc",
        teach_script=shipped("teach", "new_goal.toml"),
        method="continuous",
    )
    p_bar = np.asarray(NEW_GOAL)
    assert len(r.summary["ttc"]["transitions"]) <= MAX_TRANSITIONS
    assert np.linalg.norm(np.asarray(r.summary["frames"]["ee"]["final"]) - p_bar) < 0.005
    new, _ = refine_primitive(prim, read_run_demo(r.log), eta=0.7)
    g0, g1 = generate(prim.model), generate(new.model)
    before = np.linalg.norm(g0.mean[-1] - p_bar)
    after = np.linalg.norm(g1.mean[-1] - p_bar)
    assert after < SHARE_LEFT * before, (before, after)
    assert g1.mean[:, 2].min() > 0.0
