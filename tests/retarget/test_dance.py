"""The synthetic dancer and its retargeting: the seed's failure mode (hand above the head)."""

from __future__ import annotations

import numpy as np

from kinteach.demo.dance import DancerBody, DanceSpec, dance_markers, raise_profile
from kinteach.retarget import retarget

FACE_TOL_M = 0.05  # m: "in front of the face" = within 5 cm of the head marker's height
ABOVE_HEAD_M = 0.10  # m: the retargeted hand clears the robot's head frame by at least this
UPRIGHT_DEG = 30.0  # deg: a sane torso: each tilt joint within this of upright
RAISED = 0.999  # raise_profile above this: the hand is at the face


def test_dancer_moves_the_right_hand_horizontally_in_front_of_the_face() -> None:
    """While raised, the right hand stays at face height (head marker +-5 cm), 0.2-0.4 m in front
    of the head, and sweeps sideways by more than 0.3 m; it starts and ends low (in front of the
    belly, > 0.3 m below the head); the same seed gives the same markers."""
    spec = DanceSpec()
    a = dance_markers(DancerBody(), spec, np.random.default_rng(0))
    b = dance_markers(DancerBody(), spec, np.random.default_rng(0))
    np.testing.assert_array_equal(a.positions, b.positions)
    hand, head = a.marker("r_hand"), a.marker("head")
    up = raise_profile(a.t, spec.duration) > RAISED
    assert up.sum() > 0.5 * a.t.size
    assert np.abs(hand[up, 2] - head[up, 2]).max() < FACE_TOL_M
    dx = hand[up, 0] - head[up, 0]
    assert dx.min() > 0.2 and dx.max() < 0.4
    assert np.ptp(hand[up, 1]) > 0.3
    assert head[0, 2] - hand[0, 2] > 0.3 and head[-1, 2] - hand[-1, 2] > 0.3
    assert a.t.size == round(spec.duration * spec.rate) + 1


def test_retargeted_dance_puts_the_robot_hand_above_its_head(justin, mapping) -> None:
    """Retargeted to justin19 (5 s of the dance), the robot's right hand is above its head
    frame (head_link_2) by more than 10 cm whenever the dancer's hand is at its face: the
    kinematic differences, not the dancer, lift it ([Lee2011] VI, Fig. 5(a)); the torso stays
    near upright (tilt joints within 30 deg of 0) and the chest level (the mimic joints)."""
    import mujoco

    from kinteach.retarget.model import build_floating_model

    spec = DanceSpec(duration=5.0)
    markers = dance_markers(DancerBody(), spec, np.random.default_rng(0))
    res = retarget(justin, markers, mapping)
    fm = build_floating_model(justin, {}, 0.0)
    data = mujoco.MjData(fm.model)
    up = raise_profile(res.t, spec.duration) > RAISED
    lift, tilt = [], []
    chest = fm.link_site[justin.link("chest")]
    for q in res.q[up]:
        fm.set_joints(data, q, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        z = data.site_xpos
        lift.append(z[fm.link_site["r_hand"], 2] - z[fm.link_site[justin.link("head")], 2])
        tilt.append(abs(data.site_xmat[chest].reshape(3, 3)[2, 2] - 1.0))
    assert min(lift) > ABOVE_HEAD_M
    assert np.degrees(np.abs(res.q[:, 1:3])).max() < UPRIGHT_DEG
    assert max(tilt) < 1e-6
