"""Helpers of the retarget tests (a uniquely named module): FK-made markers, smooth paths."""

from __future__ import annotations

import numpy as np

from kinteach.retarget import MarkerTrajectory
from kinteach.retarget.model import build_floating_model

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def fk_markers(robot, mapping, t: np.ndarray, Q: np.ndarray) -> MarkerTrajectory:
    """Markers at the mapped robot points by forward kinematics of Q (T, nq), fixed base."""
    import mujoco

    fm = build_floating_model(robot, {s.marker: (s.link, s.offset) for s in mapping.springs}, 0.0)
    data = mujoco.MjData(fm.model)
    sites = [fm.marker_site[s.marker] for s in mapping.springs]
    P = np.empty((t.size, len(sites), 3))
    for k in range(t.size):
        fm.set_joints(data, Q[k], np.zeros(3), IDENTITY)
        P[k] = data.site_xpos[sites]
    return MarkerTrajectory(t, mapping.markers, P, source="<fk>")


def smooth_joint_path(robot, t: np.ndarray, seed: int = 0) -> np.ndarray:
    """A smooth joint path (T, nq) from home: +-0.3 rad sines at 0.12-0.3 Hz, faded in."""
    rng = np.random.default_rng(seed)
    A = rng.uniform(-0.3, 0.3, robot.nq)  # (nq,) rad
    f = rng.uniform(0.12, 0.3, robot.nq)  # (nq,) Hz
    fade = 1.0 - np.exp(-t[:, None] / 0.5)
    Q = robot.home + A * fade * np.sin(2 * np.pi * f * t[:, None])
    return np.clip(Q, robot.q_min + 0.1, robot.q_max - 0.1)
