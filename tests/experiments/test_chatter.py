"""Tests of kinteach.experiments.chatter (issue 14 item 5)."""

from __future__ import annotations

import numpy as np

from kinteach.experiments.chatter import MAX_REVERSALS, MAX_TRANSITIONS, Switching, reversals


def test_reversals_count_swings_not_noise() -> None:
    """A weight that rises once and stays has no reversal; a square wave of amplitude 1 has one
    per edge after the first; wiggles smaller than SWING do not count."""
    t = np.linspace(0.0, 1.0, 1001)
    assert reversals(np.clip(5 * t, 0, 1)) == 0
    square = (np.sin(2 * np.pi * 5 * t) > 0).astype(float)  # 10 edges
    assert reversals(square) == 9
    assert reversals(0.5 + 0.04 * np.sin(2 * np.pi * 20 * t)) == 0


def test_switching_score_is_the_worse_share_of_its_bound() -> None:
    """score > 1 exactly when either count exceeds its bound."""
    assert Switching(MAX_TRANSITIONS, MAX_REVERSALS).score == 1.0
    assert Switching(MAX_TRANSITIONS + 1, 0).score > 1.0
    assert Switching(2, 0).score < 1.0


def test_no_chatter_claim_discriminates_only_with_a_chattering_control() -> None:
    """common.no_chatter_claim holds for a few transitions; it discriminates when its control
    (the rule off) chatters and not when the control switches as few times."""
    from kinteach.experiments.common import no_chatter_claim

    calm, chatter = Switching(2, 0), Switching(40, 30)
    assert no_chatter_claim("runs", [calm, Switching(4, 1)], chatter, "run 1").discriminates
    assert not no_chatter_claim("runs", [calm], calm, "run 1").discriminates
    assert not no_chatter_claim("runs", [chatter], chatter, "run 1").passed


def test_push_tremor_alternates_about_the_step(tmp_path) -> None:
    """push_script's tremor (A, f): Hann pulses of half a period, alternating in sign along the
    push, from the start to TREMOR_TAIL_S after the stop; the script loads."""
    from kinteach.experiments.common import TREMOR_TAIL_S, push_script
    from kinteach.teach import load_teach_script

    p = tmp_path / "push.toml"
    p.write_text(push_script("p", direction=(0.0, 1.0, 0.0), magnitude=10.0, start=1.0,
                             stop=2.0, why="test", tremor=(4.0, 5.0)))  # fmt: skip
    forces = load_teach_script(p).forces
    pulses = forces[1:]
    assert len(pulses) == round((1.0 + TREMOR_TAIL_S) * 2 * 5.0)
    signs = [np.sign(f.direction[1]) for f in pulses]
    assert signs == [(-1.0) ** k for k in range(len(pulses))]
    assert all(f.magnitude == 4.0 and abs(f.stop - f.start - 0.1) < 1e-9 for f in pulses)
