"""``kinteach refine``: one incremental refinement with a forgetting factor."""

from __future__ import annotations

import click

from kinteach.cli.options import (
    emit_json,
    force_option,
    incomplete_logs,
    json_option,
    output_option,
    say,
)


def _parse_window(text: str | None):
    if text is None:
        return "auto"
    if text == "all":
        return "all"
    parts = text.split(":")
    if len(parts) != 2:
        raise click.BadParameter(f"expected T0:T1 in seconds or 'all', got {text!r}")
    try:
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise click.BadParameter(f"expected T0:T1 in seconds or 'all', got {text!r}") from None


@click.command()
@click.argument("primitive", type=click.Path(dir_okay=False))
@click.argument("demo", type=click.Path(dir_okay=False))
@click.option(
    "--eta",
    type=float,
    required=True,
    help="Forgetting factor in [0, 1]: weight of the new demonstration.",
)
@output_option("Refined primitive JSON to write.")
@click.option(
    "--window",
    default=None,
    metavar="T0:T1|all",
    help="Correction window in s. A state is updated only when its responsibility in the "
    "generated motion stays <= 1 % outside the window; every other state keeps its parameters "
    "exactly, so the motion outside it is unchanged. Default: the run log's interaction mask "
    "(or the whole demo if it has none).",
)
@click.option(
    "--dims",
    default=None,
    metavar="NAMES",
    help="Comma-separated dims or frames to update (e.g. r_hand,r_elbow); the others "
    "keep their motion and tube. Default: every dim.",
)
@click.option(
    "--topic",
    default=None,
    help="DEMO is a ROS 2 bag: the topic to read (JointState, PoseStamped, or TFMessage with "
    "--link).",
)
@click.option("--link", default=None, help="With a /tf topic: the link that is the frame.")
@click.option(
    "--robot",
    default=None,
    metavar="NAME|PATH",
    help="Turn a joint-space DEMO into the primitive's frame positions by this robot's FK.",
)
@force_option
@json_option
def refine(primitive, demo, eta, output, window, dims, topic, link, robot, force, as_json):
    """Refine PRIMITIVE with one new DEMO (CSV, NPZ, a kinteach run log or a ROS 2 bag .mcap).

    \b
    Example:
      kinteach run --robot lwr4 --primitive primitives/pick.json --controller ttc \\
          --teach-script teach/new_goal.toml -o r1.mcap
      kinteach refine primitives/pick.json r1.mcap --eta 0.6 -o pick.r2.json
      kinteach refine primitives/pick.json demos/pick_new_goal/demo_00.csv --eta 0.5 \\
          --window 3:12 -o pick.r2b.json
    """
    from kinteach import api
    from kinteach.demo.readers import read_demo
    from kinteach.fileio import check_output_path

    win = _parse_window(window)
    if output != "-":
        check_output_path(output, force=force)
    prim = api.load_primitive(primitive)
    names = [d.strip() for d in dims.split(",") if d.strip()] if dims else None
    with incomplete_logs() as incomplete:
        if topic is None and robot is None:
            d = read_demo(demo, primitive=prim)
        else:
            from kinteach.demo.sources import read_sources

            frame = prim.frame if link is None else f"{prim.frame}={link}"
            (d,), _ = read_sources([demo], None, frame=frame, topic=topic, robot=robot)
    new, report = api.refine_with_report(
        prim,
        d,
        eta=eta,
        window=win,
        dims=names,
        on_warning=lambda message: say(f"warning: {message}"),
    )
    sha = api.save_primitive(new, output, force=force)
    summary = {
        "output": output,
        "content_sha256": sha,
        "revision": new.revision,
        "parent_sha256": new.parent_sha256,
        "eta": eta,
        "window": list(report.window) if report.window else None,
        "updated_states": list(report.updated_states),
        "split_states": list(report.split_states),
        "states": new.model.n_states,
        "iterations": report.iterations,
        "truncated": incomplete["truncated"],
    }
    if as_json:
        emit_json(summary)
    else:
        win_txt = (
            f"window {report.window[0]:.2f}-{report.window[1]:.2f} s"
            if report.window
            else "whole demo"
        )
        say(
            f"refined {output}: revision {new.revision} (eta {eta}, {win_txt}), updated states "
            f"{list(report.updated_states)} of {new.model.n_states}"
            + (
                f" (state {report.split_states[0]} split at the touch)"
                if report.split_states
                else ""
            )
            + f", sha {sha[:12]}"
        )
