"""Fixtures for the estimation tests: the lwr4 in Pinocchio and MuJoCo, and a minimal stepper.

The stepper is the loop contract of ``kinteach.control.interface`` written out (computeAllTerms,
updateFramePlacements, controller, observer, mj_step), independent of ``kinteach.sim.loop``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest


@dataclass
class Lwr:
    robot: object
    model: object
    data: object
    mj: object
    md: object


@pytest.fixture(scope="module")
def lwr() -> Lwr:
    mujoco = pytest.importorskip("mujoco")
    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    mj = robot.mujoco(timestep=1e-3)
    # The limits the robot declares (guards against the MuJoCo limits being converted twice).
    mj.model.jnt_range[:] = np.c_[robot.q_min, robot.q_max]
    return Lwr(robot, model, data, mj, mujoco.MjData(mj.model))


def push(md, body: int, point: np.ndarray, f: np.ndarray) -> None:
    """Apply world force ``f`` at world ``point`` on MuJoCo body ``body`` (xfrc_applied acts at
    the body's CoM: add the moment of the offset). ``xipos`` is one step behind qpos after
    mj_step: the loop below calls mj_forward-consistent data (set_state) or tolerates 1 step."""
    md.xfrc_applied[body, :3] = f
    md.xfrc_applied[body, 3:] = np.cross(point - md.xipos[body], f)
