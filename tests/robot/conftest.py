"""Shared helpers for the robot tests: forward kinematics of every link in three libraries."""

from __future__ import annotations

import numpy as np
import pytest

from kinteach.robot import Robot, load_robot

SHIPPED = ("lwr4", "justin19")


@pytest.fixture(scope="module", params=SHIPPED)
def shipped(request) -> Robot:
    """Each shipped robot, loaded once per module."""
    return load_robot(request.param)


def random_configs(robot: Robot, n: int, seed: int = 0) -> np.ndarray:
    """(n, nq) configurations uniform within the joint limits (+-pi where unlimited)."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    return rng.uniform(lo, hi, size=(n, robot.nq))


def fk_pinocchio(robot: Robot, qs: np.ndarray) -> dict[str, np.ndarray]:
    """link -> (n, 4, 4) world poses from Pinocchio."""
    import pinocchio as pin

    model, data = robot.pinocchio()
    ids = {link: robot.frame_id(model, link) for link in robot.links}
    out = {link: np.empty((len(qs), 4, 4)) for link in robot.links}
    for k, q in enumerate(qs):
        pin.framesForwardKinematics(model, data, q)
        for link, i in ids.items():
            out[link][k] = data.oMf[i].homogeneous
    return out


def fk_mujoco(robot: Robot, qs: np.ndarray) -> dict[str, np.ndarray]:
    """link -> (n, 4, 4) world poses of the link sites in MuJoCo."""
    import mujoco

    mj = robot.mujoco()
    data = mujoco.MjData(mj.model)
    out = {link: np.tile(np.eye(4), (len(qs), 1, 1)) for link in robot.links}
    for k, q in enumerate(qs):
        mj.set_state(data, q, np.zeros(robot.nq))
        for link, s in mj.link_site.items():
            out[link][k, :3, :3] = data.site_xmat[s].reshape(3, 3)
            out[link][k, :3, 3] = data.site_xpos[s]
    return out


def fk_yourdfpy(robot: Robot, qs: np.ndarray) -> dict[str, np.ndarray]:
    """link -> (n, 4, 4) world poses from yourdfpy (its own URDF parser; mimic handled by it),
    reading the text kinteach simulates (a named robot's off-arm joints locked in it)."""
    import io

    import yourdfpy

    u = yourdfpy.URDF.load(
        io.BytesIO(robot.urdf_text.encode("utf-8")),
        load_meshes=False,
        build_collision_scene_graph=False,
    )
    out = {link: np.empty((len(qs), 4, 4)) for link in robot.links}
    for k, q in enumerate(qs):
        u.update_cfg(dict(zip(robot.joint_names, q, strict=True)))
        for link in robot.links:
            out[link][k] = u.get_transform(link, u.base_link)
    return out


class Helpers:
    """The helpers above, handed to tests as the ``helpers`` fixture (tests import no conftest)."""

    random_configs = staticmethod(random_configs)
    fk_pinocchio = staticmethod(fk_pinocchio)
    fk_mujoco = staticmethod(fk_mujoco)
    fk_yourdfpy = staticmethod(fk_yourdfpy)


@pytest.fixture(scope="session")
def helpers() -> type[Helpers]:
    return Helpers
