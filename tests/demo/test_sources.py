"""kinteach.demo.sources: the frame a demo's columns describe."""

from __future__ import annotations


def test_columns_frame_names_one_frames_position() -> None:
    """``columns_frame``: F for exactly F.x, F.y, F.z, else None (learn's default --frame)."""
    from kinteach.demo.sources import columns_frame

    assert columns_frame(["r_hand.x", "r_hand.y", "r_hand.z"]) == "r_hand"
    assert columns_frame(["x", "y", "z"]) is None
    assert columns_frame(["r_hand.x", "r_hand.y", "l_hand.z"]) is None
    assert columns_frame(["r_hand.x", "r_hand.z", "r_hand.y"]) is None
    assert columns_frame(["r_hand.x", "r_hand.y", "r_hand.z", "r_hand.rx"]) is None
