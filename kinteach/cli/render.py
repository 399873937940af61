"""``kinteach render``: a run log replayed as a video or a strip of snapshots."""

from __future__ import annotations

import click

from kinteach.cli.options import emit_json, force_option, json_option, output_option, say


@click.command()
@click.argument("log", type=click.Path(dir_okay=False))
@output_option("Video (.mp4, .gif) or snapshot strip (.png) to write.")
@click.option(
    "--fps",
    type=float,
    default=25.0,
    show_default=True,
    help="Frames per second of sim time (one frame per 1/fps s).",
)
@click.option(
    "--size", default="640x480", show_default=True, metavar="WxH", help="Frame size in pixels."
)
@click.option(
    "--camera",
    default=None,
    metavar="AZ,EL,DIST[,X,Y,Z]",
    help="Free camera: azimuth, elevation (deg), distance (m), look-at point (m). Default: "
    "across the teacher's mean force, -30 deg, 2.2 m, the middle of the robot and its path.",
)
@click.option(
    "--snapshots",
    default=None,
    metavar="T1,T2,...",
    help="Write a strip of frames at these sim times (s) instead of a video (.png).",
)
@force_option
@json_option
def render(log, output, fps, size, camera, snapshots, force, as_json):
    """Replay the run in LOG (a kinteach run log) with MuJoCo's offscreen renderer: the robot,
    its reference path, the tube (if any), the teacher's force as a red arrow at its point and
    the estimated contact point (yellow). Without a display it needs MUJOCO_GL=egl (set by
    kinteach when DISPLAY is unset).

    \b
    Example:
      kinteach run --robot lwr4 --primitive primitives/pick.json --controller ttc \
          --teach-script teach/ee_push_20N.toml --duration 3 -o r1.mcap
      kinteach render r1.mcap -o r1.mp4 --fps 25 --size 800x600
      kinteach render r1.mcap -o r1.png --snapshots 0,1,2,2.9
    """
    from kinteach.errors import InputError
    from kinteach.render import Camera, parse_size, render_video, write_snapshots

    view, wh = Camera.parse(camera), parse_size(size)
    if output.lower().endswith(".png"):
        times = _times(snapshots)
        report = write_snapshots(log, output, times, size=wh, camera=view, force=force)
    elif snapshots is not None:
        raise InputError("--snapshots writes a strip of frames: give -o OUT.png", path=output)
    else:
        report = render_video(log, output, fps=fps, size=wh, camera=view, force=force)
    if as_json:
        emit_json({"output": report.output, "frames": report.frames, "times": list(report.times)})
    else:
        say(f"rendered {report.frames} frame(s) of {log} into {report.output}")


def _times(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(t) for t in text.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected times in s like 0,2.5,5, got {text!r}") from None
