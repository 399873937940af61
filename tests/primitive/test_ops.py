"""Learning and refining primitives from files: time axes, eta = 0 / 1, warnings."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.demo.readers import read_demo
from kinteach.demo.types import Demo
from kinteach.errors import InputError
from kinteach.hmm import generate
from kinteach.primitive.ops import learn_primitive, refine_primitive
from kinteach.resources import data_dir

GOAL = 5e-3  # m: eta = 1 reproduces the new demonstration's goal (issue 12 item 4)


@pytest.fixture(scope="module")
def pick_demos():
    return [read_demo(data_dir("demos") / f"pick/demo_{i:02d}.csv") for i in range(6)]


@pytest.fixture(scope="module")
def aligned(pick_demos):
    prim, _ = learn_primitive(pick_demos[:5], n_states=7)
    return prim


def test_learn_records_its_time_axis(aligned, pick_demos):
    """The default time axis is aligned; the provenance holds the mode, the common duration
    (the demos' median) and one warp per demo; raw time records its mode too."""
    time = aligned.provenance["time"]
    durations = [d.t[-1] - d.t[0] for d in pick_demos[:5]]
    assert time["mode"] == "aligned" and len(time["warps"]) == 5
    assert time["duration_s"] == pytest.approx(np.median(durations), abs=0.011)
    assert aligned.model.blend == "smooth" and aligned.model.phase_means is not None
    raw, _ = learn_primitive(pick_demos[:5], n_states=7, time="raw", blend="eq1")
    assert raw.provenance["time"]["mode"] == "raw" and raw.model.blend == "eq1"


def test_eta_one_reproduces_a_new_demonstration_and_eta_zero_the_parent(aligned, pick_demos):
    """A demonstration the primitive was not learned from (demo_05, its own timing): eta = 1
    ends within GOAL of its goal; eta = 0 returns the parent's motion."""
    new = pick_demos[5]
    child, _ = refine_primitive(aligned, new, eta=1.0, window="all")
    end = generate(child.model).mean[-1]
    assert np.linalg.norm(end - new.data[-1]) < GOAL
    same, _ = refine_primitive(aligned, new, eta=0.0, window="all")
    np.testing.assert_array_equal(generate(same.model).mean, generate(aligned.model).mean)
    assert child.provenance["time"]["warps"][0]["mode"] == "aligned"


def test_refine_warns_about_a_demo_that_does_not_fit(aligned, pick_demos):
    """A demo twice as long, starting 10 cm away, with an extra column: three warnings that say
    what was done; the refinement still runs."""
    d = pick_demos[5]
    odd = Demo(
        t=d.t * 2.0,
        data=np.column_stack([d.data + [0.1, 0.0, 0.0], np.zeros(len(d.t))]),
        columns=(*d.columns, "gripper"),
        source="odd.csv",
    )
    heard: list[str] = []
    refine_primitive(aligned, odd, eta=0.5, window="all", on_warning=heard.append)
    assert any("lasts" in m and "mapped onto" in m for m in heard), heard
    assert any("starts" in m and "from the primitive's start" in m for m in heard), heard
    assert any("gripper" in m for m in heard), heard


def test_unknown_time_mode_is_an_input_error(pick_demos):
    """--time must be aligned, scaled or raw."""
    with pytest.raises(InputError, match="aligned, scaled, raw"):
        learn_primitive(pick_demos[:2], n_states=3, time="dtw")
