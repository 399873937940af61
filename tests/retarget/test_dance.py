"""The synthetic dancer and its retargeting: the seed's failure mode (hand above the head)."""

from __future__ import annotations

import numpy as np

from kinteach.demo.dance import DancerBody, DanceSpec, dance_markers
from kinteach.retarget import retarget

FACE_TOL_M = 0.05  # m: "in front of the face" = within 5 cm of the head marker's height
ABOVE_HEAD_M = 0.10  # m: the retargeted hand clears the robot's head frame by at least this


def test_dancer_moves_the_right_hand_horizontally_in_front_of_the_face() -> None:
    """The right hand stays at face height (head marker +-5 cm), 0.2-0.4 m in front of the head,
    and sweeps sideways by more than 0.3 m; the same seed gives the same markers."""
    spec = DanceSpec()
    a = dance_markers(DancerBody(), spec, np.random.default_rng(0))
    b = dance_markers(DancerBody(), spec, np.random.default_rng(0))
    np.testing.assert_array_equal(a.positions, b.positions)
    hand, head = a.marker("r_hand"), a.marker("head")
    assert np.abs(hand[:, 2] - head[:, 2]).max() < FACE_TOL_M
    assert 0.2 < (hand[:, 0] - head[:, 0]).min() and (hand[:, 0] - head[:, 0]).max() < 0.4
    assert np.ptp(hand[:, 1]) > 0.3
    assert a.t.size == round(spec.duration * spec.rate) + 1


def test_retargeted_dance_puts_the_robot_hand_above_its_head(justin, mapping) -> None:
    """Retargeted to justin19 (4 s of the dance), the robot's right hand is above its head
    frame (head_link_2) by more than 10 cm throughout: the kinematic differences, not the
    dancer, lift it ([Lee2011] VI, Fig. 5(a))."""
    import mujoco

    from kinteach.retarget.model import build_floating_model

    markers = dance_markers(DancerBody(), DanceSpec(duration=4.0), np.random.default_rng(0))
    res = retarget(justin, markers, mapping)
    fm = build_floating_model(justin, {}, 0.0)
    data = mujoco.MjData(fm.model)
    lift = []
    for q in res.q:
        fm.set_joints(data, q, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        z = data.site_xpos
        lift.append(z[fm.link_site["r_hand"], 2] - z[fm.link_site[justin.link("head")], 2])
    assert min(lift) > ABOVE_HEAD_M
