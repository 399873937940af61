"""Suite-wide settings and fixtures: MuJoCo renders offscreen with EGL when there is no display;
``sim``, the lwr4 at 1 ms (the control and native tests' robot)."""

import os

import pytest

DT = 1e-3  # s, the control period of the simulated loops

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="module")
def sim():
    """(robot, pin model, pin data, MujocoRobot, MjData) of the lwr4 at 1 ms."""
    import mujoco

    from kinteach.robot import load_robot

    robot = load_robot("lwr4")
    model, data = robot.pinocchio()
    mj = robot.mujoco(timestep=DT)
    return robot, model, data, mj, mujoco.MjData(mj.model)
