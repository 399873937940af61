"""A run's overlays in a MuJoCo scene: the reference path, the tube, the path so far, the
teacher's force as an arrow at its point and the estimated contact point.

Colours: reference path blue, travelled path grey, tube translucent green spheres of the tube
radius along the reference, teacher force red arrow (length ``ARROW_M_PER_N`` per newton, its head
at the point it pushes), estimated contact point a yellow sphere with the estimated force as a
thin orange arrow. Geoms are appended to ``scene.geoms`` after ``update_scene`` (the
``mujoco.Renderer`` idiom), up to the scene's ``maxgeom``.

The contact point drawn is where the estimator puts it: the end of the contact link, i.e. the
origin of the link's child body, or the primitive's frame for the last link
(``kinteach.estimation.contact``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinteach.render.replay import Replay, Sample

ARROW_M_PER_N = 0.015  # m of arrow per N: a 20 N push is a 0.3 m arrow
ARROW_MAX_M = 0.5  # longest arrow [m] (a 500 N push would leave the picture)
PATH_SEGMENTS = 150  # at most this many segments per drawn path
TUBE_SPHERES = 25  # tube radius drawn as this many spheres along the reference

REF_RGBA = (0.15, 0.35, 0.95, 1.0)
TRAIL_RGBA = (0.3, 0.3, 0.3, 1.0)
TUBE_RGBA = (0.2, 0.8, 0.3, 0.15)
FORCE_RGBA = (0.9, 0.1, 0.1, 1.0)
CONTACT_RGBA = (1.0, 0.85, 0.0, 1.0)
ESTIMATE_RGBA = (1.0, 0.5, 0.0, 0.9)


def _add(scene: Any) -> Any | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return g


def _sphere(scene: Any, p: np.ndarray, r: float, rgba: tuple[float, ...]) -> None:
    import mujoco

    g = _add(scene)
    if g is not None:
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([r, r, r]), p,
                            np.eye(3).ravel(), np.array(rgba, dtype=np.float32))  # fmt: skip


def _connector(scene: Any, kind: int, width: float, a: np.ndarray, b: np.ndarray, rgba) -> None:
    import mujoco

    g = _add(scene)
    if g is not None:
        mujoco.mjv_initGeom(g, kind, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                            np.array(rgba, dtype=np.float32))  # fmt: skip
        mujoco.mjv_connector(g, kind, width, a, b)


def _polyline(scene: Any, P: np.ndarray, rgba: tuple[float, ...], width: float) -> None:
    """Line segments through ``P`` (n, 3) [m], ``width`` in pixels (MuJoCo's LINE geoms: a
    capsule per segment costs ~0.3 ms each in a software GL, lines almost nothing)."""
    import mujoco

    P = P[np.all(np.isfinite(P), axis=1)]  # (n, 3)
    if len(P) < 2:
        return
    idx = np.unique(np.linspace(0, len(P) - 1, min(len(P), PATH_SEGMENTS + 1)).astype(int))
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        if np.linalg.norm(P[b] - P[a]) > 1e-6:
            _connector(scene, mujoco.mjtGeom.mjGEOM_LINE, width, P[a], P[b], rgba)


def add_arrow(
    scene: Any, p: np.ndarray, f: np.ndarray, rgba: tuple[float, ...], width: float
) -> None:
    """An arrow along force ``f`` [N] whose head is at ``p`` [m] (a hand pushing in), of
    length ``ARROW_M_PER_N * |f|`` up to ``ARROW_MAX_M``.

    ``mjv_connector`` sets the arrow's ``size[2]`` to ``|to - from|``, but MuJoCo's renderer
    draws an ARROW geom ``size[2] / 2`` long (measured with mujoco 4.2: the head stopped half
    way, ``tests/render`` checks the pixels), so the length is doubled after the call.
    """
    import mujoco

    n = float(np.linalg.norm(f))
    if n < 1e-6:
        return
    length = min(ARROW_MAX_M, ARROW_M_PER_N * n)
    _connector(scene, mujoco.mjtGeom.mjGEOM_ARROW, width, p - f / n * length, p, rgba)
    if scene.ngeom and scene.geoms[scene.ngeom - 1].type == mujoco.mjtGeom.mjGEOM_ARROW:
        scene.geoms[scene.ngeom - 1].size[2] = 2.0 * length


def contact_point(mj: Any, data: Any, replay: Replay, sample: Sample) -> np.ndarray | None:
    """World position [m] of the end of the estimated contact link (see the module docstring)."""
    link = sample.contact_link
    if link is None or link not in mj.link_body:
        return None
    body = mj.link_body[link]
    children = [b for b in range(mj.model.nbody) if mj.model.body_parentid[b] == body and b != body]
    if children:
        return np.array(data.xpos[min(children)])
    i = max(0, int(np.searchsorted(replay.path_t, sample.t + 1e-9, side="right")) - 1)
    p = replay.path[i] if replay.path.size else None
    return None if p is None or not np.all(np.isfinite(p)) else p


def draw_overlays(scene: Any, mj: Any, data: Any, replay: Replay, sample: Sample) -> None:
    """Append the run's overlays at ``sample`` to ``scene`` (see the module docstring)."""
    k = int(np.searchsorted(replay.path_t, sample.t + 1e-9, side="right"))  # samples so far
    _polyline(scene, replay.ref, REF_RGBA, 3.0)
    _polyline(scene, replay.path[:k], TRAIL_RGBA, 2.0)
    ok = np.isfinite(replay.radius) & np.all(np.isfinite(replay.ref), axis=1)
    if ok.any():
        idx = np.flatnonzero(ok)
        for i in idx[np.linspace(0, len(idx) - 1, min(len(idx), TUBE_SPHERES)).astype(int)]:
            _sphere(scene, replay.ref[i], float(replay.radius[i]), TUBE_RGBA)
    for push in sample.pushes:
        add_arrow(scene, np.array(push.point), np.array(push.force), FORCE_RGBA, 0.02)
    c = contact_point(mj, data, replay, sample)
    if c is not None:
        _sphere(scene, c, 0.025, CONTACT_RGBA)
        if sample.f_est is not None:
            add_arrow(scene, c, sample.f_est, ESTIMATE_RGBA, 0.006)


DEFAULT_AZIMUTH_DEG = 135.0  # a view of the robot from the front left, without a teacher


def default_azimuth(replay: Replay) -> float:
    """A camera azimuth [deg] looking across the teacher's mean horizontal force (of the two
    such views, the one nearer ``DEFAULT_AZIMUTH_DEG``), so its arrows are not hidden behind
    the arm; ``DEFAULT_AZIMUTH_DEG`` when the run has no teacher force."""
    F = np.zeros(2)  # (2,) N, sum of the applied forces' horizontal parts
    for w in replay.wrench:
        for a in w.get("applied", []):
            f = a.get("force")
            if f is not None and None not in f:
                F += np.asarray(f[:2], dtype=float)
    if np.linalg.norm(F) < 1e-9:
        return DEFAULT_AZIMUTH_DEG
    angle = np.degrees(np.arctan2(F[1], F[0]))
    views = (angle + 90.0, angle - 90.0)
    return float(min(views, key=lambda a: abs((a - DEFAULT_AZIMUTH_DEG + 180.0) % 360.0 - 180.0)))


def default_lookat(mj: Any, data: Any, replay: Replay) -> np.ndarray:
    """The middle of the robot's bodies (at the first frame) and its reference path [m]."""
    pts = [np.array(data.xpos[1:])]
    ref = replay.ref[np.all(np.isfinite(replay.ref), axis=1)]
    if len(ref):
        pts.append(ref)
    P = np.vstack(pts)  # (n, 3)
    return 0.5 * (P.min(axis=0) + P.max(axis=0))
