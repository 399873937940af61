"""Frames of a run log: the robot set to each logged state and drawn by MuJoCo's offscreen
renderer (``MUJOCO_GL=egl`` without a display), with the run's overlays (``draw``).

``frame_times(duration, fps)`` is the video's clock: one frame per ``1/fps`` of sim time,
``t_k = k / fps`` for ``k = 0 .. floor(duration * fps)``. ``iter_frames`` yields the frames
one by one (memory: one frame), each an (H, W, 3) uint8 array.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.errors import InputError
from kinteach.render.camera import Camera
from kinteach.render.replay import Replay

FLOOR_RGBA = (0.85, 0.85, 0.82, 1.0)
HEADLIGHT_AMBIENT = (0.45, 0.45, 0.45)
HEADLIGHT_DIFFUSE = (0.6, 0.6, 0.6)
FLOOR_HALF_M = 1.5  # half side of the drawn floor [m]


def frame_times(duration: float, fps: float) -> np.ndarray:
    """(K,) s, the sim times of a video's frames (see the module docstring)."""
    if not (math.isfinite(fps) and 0.0 < fps <= 240.0):
        raise InputError(f"--fps must be in (0, 240], got {fps}")
    return np.arange(int(math.floor(duration * fps + 1e-9)) + 1) / fps


def robot_of(replay: Replay) -> Any:
    """The replayed robot's MuJoCo model: the shipped or named robot, else the URDF attached
    to the log (mesh-free robots only)."""
    from kinteach.robot import load_robot

    try:
        return load_robot(replay.robot).mujoco()
    except InputError:
        if not replay.urdf:
            raise
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "robot.urdf"
        p.write_text(replay.urdf, encoding="utf-8")
        return load_robot(os.fspath(p)).mujoco()


class FrameRenderer:
    """Renders a replay's states at given times (holds one ``mujoco.Renderer``; close it)."""

    def __init__(self, replay: Replay, size: tuple[int, int], camera: Camera) -> None:
        import mujoco

        self.replay = replay
        self.mj = robot_of(replay)
        model = self.mj.model
        w, h = size
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), w)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), h)
        model.vis.headlight.ambient[:] = HEADLIGHT_AMBIENT  # the models have no lights of their own
        model.vis.headlight.diffuse[:] = HEADLIGHT_DIFFUSE
        self.data = mujoco.MjData(model)
        try:
            self.renderer = mujoco.Renderer(model, height=h, width=w, max_geom=4000)
        except Exception as e:  # no GL context: say how to get one
            raise InputError(
                f"cannot render offscreen ({type(e).__name__}: {e}); without a display set "
                "MUJOCO_GL=egl (or osmesa)"
            ) from None
        self.mj.set_state(self.data, replay.q[0], np.zeros(replay.q.shape[1]))
        from kinteach.render.draw import default_azimuth, default_lookat

        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        az = camera.azimuth if camera.azimuth is not None else default_azimuth(replay)
        self.camera.azimuth, self.camera.elevation = az, camera.elevation
        self.camera.distance = camera.distance
        look = (
            camera.lookat
            if camera.lookat is not None
            else default_lookat(self.mj, self.data, replay)
        )
        self.camera.lookat[:] = look

    def render(self, t: float) -> np.ndarray:
        """(H, W, 3) uint8: the robot as logged at sim time ``t`` with the overlays."""
        import mujoco

        from kinteach.render.draw import draw_overlays

        sample = self.replay.at(t)
        self.mj.set_state(self.data, sample.q, np.zeros(len(sample.q)))  # poses only
        self.renderer.update_scene(self.data, camera=self.camera)
        scene = self.renderer.scene
        if scene.ngeom < scene.maxgeom:  # the floor
            g = scene.geoms[scene.ngeom]
            scene.ngeom += 1
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_PLANE,
                np.array([FLOOR_HALF_M, FLOOR_HALF_M, 0.05]),
                np.zeros(3),
                np.eye(3).ravel(),
                np.array(FLOOR_RGBA, dtype=np.float32),
            )
        draw_overlays(scene, self.mj, self.data, self.replay, sample)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def iter_frames(
    replay: Replay, times: Iterable[float], size: tuple[int, int], camera: Camera
) -> Iterator[np.ndarray]:
    """The frames at ``times`` (see the module docstring)."""
    with FrameRenderer(replay, size, camera) as r:
        for t in times:
            yield r.render(float(t))
