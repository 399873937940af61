"""The lwr4 in Pinocchio and MuJoCo for the estimation tests, and a point-force helper.

The tests step MuJoCo themselves with the loop contract of ``kinteach.control.interface``
(computeAllTerms, updateFramePlacements, controller, observer, mj_step), independent of
``kinteach.sim.loop``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Lwr:
    robot: object
    model: object
    data: object
    mj: object
    md: object


def make_lwr() -> Lwr:
    import mujoco

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    mj = robot.mujoco(timestep=1e-3)
    return Lwr(robot, model, data, mj, mujoco.MjData(mj.model))


def push(md, body: int, point: np.ndarray, f: np.ndarray) -> None:
    """Apply world force ``f`` [N] at world ``point`` [m] on MuJoCo body ``body``: xfrc_applied
    acts at the body's CoM, so add the moment of the offset (``xipos`` lags qpos by one step
    after mj_step: a moment error of |f| v dt, ~0.006 Nm at 20 N and 0.3 m/s)."""
    md.xfrc_applied[body, :3] = f
    md.xfrc_applied[body, 3:] = np.cross(point - md.xipos[body], f)
