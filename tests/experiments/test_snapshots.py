"""kinteach.experiments.snapshots: Fig. 5's form refuses a stacking it does not know."""

from __future__ import annotations

import pytest

from kinteach.experiments.snapshots import STACKS, snapshot_figure


def test_snapshot_figure_names_the_allowed_stacks(tmp_path) -> None:
    """An unknown ``stack`` is a ValueError listing the allowed ones, before any rendering
    (the rendered path is covered by the a-elbow and b-dance tests' fig5_snapshots.png)."""
    with pytest.raises(ValueError, match="rows") as e:
        snapshot_figure([tmp_path / "none.mcap"], [1.0], tmp_path / "x.png", stack="grid")
    assert all(s in str(e.value) for s in STACKS) and not (tmp_path / "x.png").exists()
