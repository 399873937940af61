"""Obstacle clearance in the run summary, against hand-placed obstacles."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.sim.clearance import DISTMAX_M
from kinteach.sim.config import RunConfig

CLEARANCE_TOL_M = 1e-4  # the still robot sags < 0.1 mm under stiff joint control


def test_clearance_and_collision_of_placed_obstacles(still_primitive, ee_home) -> None:
    """A sphere 0.15 m below the flange (radius 0.05) clears it by 0.10 m; one far away is
    reported at the distance cap; one around the flange origin collides."""
    from kinteach.sim.loop import simulate
    from kinteach.sim.scene import Obstacle, Scene

    below = tuple(ee_home - np.array([0.0, 0.0, 0.15]))
    scene = Scene(
        name="test",
        obstacles=(
            Obstacle("below", "sphere", below, (0.05,)),
            Obstacle("far", "box", (30.0, 30.0, 30.0), (0.1, 0.1, 0.1)),
            Obstacle("hit", "sphere", tuple(ee_home), (0.03,)),
        ),
    )
    cfg = RunConfig("lwr4", still_primitive, controller="position", scene=scene, duration=0.2)
    obstacles = simulate(cfg).summary["obstacles"]
    assert obstacles["below"]["min_clearance_m"] == pytest.approx(0.10, abs=CLEARANCE_TOL_M)
    assert obstacles["below"]["collided"] is False
    assert obstacles["far"] == {"min_clearance_m": DISTMAX_M, "collided": False}
    assert obstacles["hit"]["collided"] is True
    assert obstacles["hit"]["min_clearance_m"] < 0.0
