"""Obstacle clearance: the smallest signed distance between each obstacle and the robot.

Computed with ``mujoco.mj_geomDistance`` between the obstacle's geom and every robot geom (geoms
on bodies other than the world), at the log rate only (a call costs a few microseconds). A
distance below ``COLLISION_TOL_M`` counts as a collision; so does any MuJoCo contact between the
obstacle and a robot geom at a sampled step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

DISTMAX_M = 10.0  # distances beyond this are reported as this (mj_geomDistance cut-off)
COLLISION_TOL_M = 1e-4  # penetration or touch, m


@dataclass(frozen=True, slots=True)
class Clearance:
    """Per-obstacle result: minimum clearance [m] over the run, and whether it collided."""

    min_clearance_m: float
    collided: bool

    def as_dict(self) -> dict:
        """Summary entry."""
        return {"min_clearance_m": round(self.min_clearance_m, 7), "collided": self.collided}


class ClearanceMonitor:
    """Tracks the minimum obstacle-robot distance over a run."""

    def __init__(self, model, obstacle_geom: Mapping[str, int]) -> None:
        import mujoco

        self._mj = mujoco
        self.model = model
        self.obstacles = dict(obstacle_geom)
        obstacle_ids = set(self.obstacles.values())
        self.robot_geoms = [
            g for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and g not in obstacle_ids
        ]
        self._robot_set = set(self.robot_geoms)
        self._min = dict.fromkeys(self.obstacles, math.inf)
        self._hit = dict.fromkeys(self.obstacles, False)
        self._fromto = np.zeros(6)

    def update(self, data) -> None:
        """Sample the distances at the current state (call after kinematics are current)."""
        if not self.obstacles:
            return
        for name, og in self.obstacles.items():
            best = self._min[name]
            for rg in self.robot_geoms:
                d = self._mj.mj_geomDistance(self.model, data, og, rg, DISTMAX_M, self._fromto)
                if d < best:
                    best = d
            self._min[name] = best
            if best < COLLISION_TOL_M:
                self._hit[name] = True
        for i in range(data.ncon):
            c = data.contact[i]
            for name, og in self.obstacles.items():
                if (c.geom1 == og and c.geom2 in self._robot_set) or (
                    c.geom2 == og and c.geom1 in self._robot_set
                ):
                    self._hit[name] = True

    def result(self) -> dict[str, Clearance]:
        """Per obstacle name."""
        return {
            n: Clearance(float(min(self._min[n], DISTMAX_M)), bool(self._hit[n]))
            for n in self.obstacles
        }
