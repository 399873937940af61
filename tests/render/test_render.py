"""``kinteach.render``: a run log as a video with one frame per 1/fps of sim time whose frames
follow the arm, and as a strip of snapshots."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from kinteach.render import Camera, render_snapshots, render_video, write_snapshots
from kinteach.render.frames import FrameRenderer, frame_times
from kinteach.render.replay import load_replay

RUN_S = 0.6  # s: the 25 N push moves the arm visibly within it (measured: ~8 cm at the EE)
SIZE = (160, 120)  # px: small frames keep the suite fast; the properties do not need more
FPS = 25.0
# mean |pixel difference| (0..255) over a frame: 0.2 s of this run moves the EE ~1 cm, which
# changes ~0.1 on a 160x120 frame (measured); the renderer repeats itself exactly (diff 0)
MOVED_PX = 0.05
PUSH = (
    'name = "side push"\n[[force]]\nframe = "ee"\nstart = 0.05\ndirection = [1.0, 0.0, 0.0]\n'
    "magnitude = 25.0\n"
)


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    """A 0.6 s TTC run of the shipped pick primitive with a 25 N sideways push at the EE."""
    from click.testing import CliRunner

    from kinteach.cli.main import cli
    from kinteach.resources import data_dir

    d = tmp_path_factory.mktemp("render")
    (d / "push.toml").write_text(PUSH)
    args = ["run", "--robot", "lwr4", "--primitive", str(data_dir("primitives") / "pick.json"),
            "--controller", "ttc", "--teach-script", str(d / "push.toml"), "--duration",
            str(RUN_S), "-o", str(d / "run.mcap")]  # fmt: skip
    res = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return d / "run.mcap"


def _mean_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(a.astype(float) - b.astype(float))))


@pytest.mark.slow
def test_video_has_one_frame_per_1_over_fps_of_sim_time(run_log, tmp_path) -> None:
    """The .mp4 holds floor(duration * fps) + 1 frames (as ffmpeg reads it back) of the size
    asked for, and its frames change from the first to the last."""
    import imageio.v3 as iio

    out = tmp_path / "run.mp4"
    report = render_video(run_log, out, fps=FPS, size=SIZE)
    duration = load_replay(run_log).duration
    expected = math.floor(duration * FPS + 1e-9) + 1
    frames = list(iio.imiter(out))
    assert report.frames == expected == len(frames)
    assert frames[0].shape == (SIZE[1], SIZE[0], 3)
    assert _mean_diff(frames[0], frames[-1]) > MOVED_PX


@pytest.mark.slow
def test_frames_change_because_the_arm_moves(run_log) -> None:
    """Rendering is repeatable (the same time twice gives the same pixels), the frames of the
    run differ over time, and a replay with the arm held at its first state (and no overlays
    that grow) gives the same frame at every time: the change is the arm's motion."""
    replay = load_replay(run_log)
    times = frame_times(replay.duration, FPS)[:: len(frame_times(replay.duration, FPS)) // 3]
    with FrameRenderer(replay, SIZE, Camera()) as r:
        moving = [r.render(t) for t in times]
        again = r.render(float(times[-1]))
    assert np.array_equal(again, moving[-1])
    assert all(_mean_diff(moving[0], f) > MOVED_PX for f in moving[1:])
    held = dataclasses.replace(
        replay,
        q=np.repeat(replay.q[:1], len(replay.q), axis=0),
        path=np.full_like(replay.path, np.nan),
        wrench_t=np.zeros(0),
        wrench=(),
    )
    with FrameRenderer(held, SIZE, Camera()) as r:
        still = [r.render(t) for t in times]
    assert all(np.array_equal(still[0], f) for f in still[1:])


@pytest.mark.slow
def test_gif_and_snapshot_strip(run_log, tmp_path) -> None:
    """A .gif holds the same frame count rule; a snapshot strip of 3 times is 3 frames wide
    plus the gaps, with a label band on top, and is what write_snapshots saves."""
    import imageio.v3 as iio

    gif = render_video(run_log, tmp_path / "run.gif", fps=10.0, size=SIZE)
    assert gif.frames == len(list(iio.imiter(tmp_path / "run.gif")))
    assert gif.frames == math.floor(load_replay(run_log).duration * 10 + 1e-9) + 1
    strip = render_snapshots(run_log, [0.0, 0.3, 0.5], size=SIZE)
    assert strip.shape[1] == 3 * SIZE[0] + 2 * 4 and strip.shape[0] > SIZE[1]
    write_snapshots(run_log, tmp_path / "s.png", [0.0, 0.3, 0.5], size=SIZE)
    assert np.array_equal(iio.imread(tmp_path / "s.png")[..., :3], strip)


def test_snapshot_times_outside_the_run_are_bad_input(run_log) -> None:
    """A snapshot time beyond the run's end is an InputError naming the log."""
    from kinteach.errors import InputError

    with pytest.raises(InputError, match="snapshots"):
        render_snapshots(run_log, [0.0, 99.0], size=SIZE)


def _overlay_geoms(replay, t: float) -> list[tuple[int, tuple[float, ...]]]:
    """(geom type, rgba) of the overlay geoms drawn at ``t`` (after the model's own)."""
    from kinteach.render.draw import draw_overlays

    with FrameRenderer(replay, SIZE, Camera()) as r:
        sample = replay.at(t)
        r.mj.set_state(r.data, sample.q, np.zeros(len(sample.q)))
        r.renderer.update_scene(r.data, camera=r.camera)
        scene = r.renderer.scene
        n0 = scene.ngeom
        draw_overlays(scene, r.mj, r.data, replay, sample)
        return [(int(g.type), tuple(round(float(c), 3) for c in g.rgba))
                for g in scene.geoms[n0 : scene.ngeom]]  # fmt: skip


def test_overlays_draw_what_the_log_holds(run_log) -> None:
    """At a time the teacher pushes, one red arrow (the push) and the reference path as lines
    are drawn; the tube's spheres appear when the log has tube radii and not otherwise."""
    import mujoco

    from kinteach.render import draw

    replay = load_replay(run_log)
    rgba = lambda c: tuple(round(v, 3) for v in c)  # noqa: E731
    geoms = _overlay_geoms(replay, 0.3)
    arrows = [g for g in geoms if g == (int(mujoco.mjtGeom.mjGEOM_ARROW), rgba(draw.FORCE_RGBA))]
    ref = [g for g in geoms if g == (int(mujoco.mjtGeom.mjGEOM_LINE), rgba(draw.REF_RGBA))]
    tube = [g for g in geoms if g[1] == rgba(draw.TUBE_RGBA)]
    assert len(arrows) == 1 and len(ref) > 10 and tube == []
    with_tube = dataclasses.replace(replay, radius=np.full(len(replay.path_t), 0.02))
    tube = [g for g in _overlay_geoms(with_tube, 0.3) if g[1] == rgba(draw.TUBE_RGBA)]
    assert len(tube) == draw.TUBE_SPHERES
    assert _overlay_geoms(replay, 0.0).count(arrows[0]) == 0  # before the push starts


def test_arrow_head_reaches_the_point() -> None:
    """A force arrow drawn at a point ends there on screen: a 20 N push straight down at the
    origin, seen from the side, has its lowest red pixels within a few pixels of the origin's
    row (MuJoCo's ARROW geoms are drawn half as long as mjv_connector says; draw corrects it)."""
    import mujoco

    from kinteach.render.draw import ARROW_M_PER_N, FORCE_RGBA, add_arrow

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.lookat[:], cam.distance, cam.azimuth, cam.elevation = [0, 0, 0], 1.5, 0.0, 0.0
    with mujoco.Renderer(model, 240, 320) as r:
        r.update_scene(data, camera=cam)
        add_arrow(r.scene, np.zeros(3), np.array([0.0, 0.0, -20.0]), FORCE_RGBA, 0.02)
        img = r.render().astype(int)
    red = (img[..., 0] > 60) & (img[..., 1] < 40) & (img[..., 2] < 40)
    rows = np.flatnonzero(red.any(axis=1))
    px_per_m = (120 - rows.min()) / (20.0 * ARROW_M_PER_N)  # the tail is 0.3 m above
    assert px_per_m > 100  # the arrow is on screen and long
    assert abs(rows.max() - 120) <= 4  # the head's tip is at the origin's row (image centre)


def test_default_camera_looks_across_the_teachers_force(run_log) -> None:
    """The run's push is along +x: the default azimuth is 90 deg (the view across it nearer
    the no-teacher default), and a run without forces gets DEFAULT_AZIMUTH_DEG."""
    from kinteach.render.draw import DEFAULT_AZIMUTH_DEG, default_azimuth

    replay = load_replay(run_log)
    assert default_azimuth(replay) == pytest.approx(90.0, abs=1e-6)
    assert default_azimuth(dataclasses.replace(replay, wrench=())) == DEFAULT_AZIMUTH_DEG
