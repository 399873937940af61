"""``kinteach learn``: batch-learn a primitive from demonstration files."""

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


@click.command()
@click.argument("demos", nargs=-1, required=True, type=click.Path(dir_okay=False))
@output_option("Primitive JSON file to write.")
@click.option("--states", "n_states", type=int, default=7, show_default=True, help="HMM states N.")
@click.option(
    "--gaussians",
    "n_gaussians",
    type=int,
    default=1,
    show_default=True,
    help="Gaussians per state M.",
)
@click.option(
    "--columns",
    default=None,
    help="Comma-separated data columns to use, in order "
    "(default: every column but t and interaction).",
)
@click.option("--name", default=None, help="Primitive name (default: the output file's stem).")
@click.option(
    "--frame",
    default=None,
    help="Robot frame the columns describe (default: F for columns F.x,F.y,F.z, else ee); "
    "NAME=LINK reads LINK's position from a ROS 2 bag's /tf topic as frame NAME.",
)
@click.option(
    "--topic",
    default=None,
    help="Topic of a ROS 2 bag (MCAP): sensor_msgs/JointState, geometry_msgs/PoseStamped or "
    "tf2_msgs/TFMessage (with --frame NAME=LINK).",
)
@click.option(
    "--robot",
    default=None,
    metavar="NAME|PATH",
    help="Turn joint-space demos into --frame's Cartesian positions by this robot's forward "
    "kinematics (without it, joint-space demos give a joint-space primitive).",
)
@click.option(
    "--units",
    default=None,
    help="Comma-separated unit per column (default: m for x/y/z, rad otherwise).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed for the initialisation.")
@click.option(
    "--time",
    "time_mode",
    type=click.Choice(["aligned", "scaled", "raw"]),
    default="aligned",
    show_default=True,
    help="Time axis: demos aligned by DTW, linearly scaled to their median duration, or the "
    "papers' raw seconds.",
)
@click.option(
    "--blend",
    type=click.Choice(["smooth", "eq1"]),
    default="smooth",
    show_default=True,
    help="How generation weighs the states: smooth (GMR weights) or [Lee2011] eq. 1 as printed.",
)
@force_option
@json_option
def learn(
    demos, output, n_states, n_gaussians, columns, name, frame, topic, robot, units, seed,
    time_mode, blend, force, as_json,
):  # fmt: skip
    """Batch-learn a left-to-right HMM primitive from DEMOS (CSV, NPZ or run logs .mcap).

    \b
    Example:
      kinteach learn demos/pick/demo_0[0-4].csv --states 7 -o pick.json
      kinteach learn demos/ros2/lwr4_pick.mcap --topic /joint_states --robot lwr4 \\
          --frame ee --states 7 -o pick_from_bag.json
    """
    from pathlib import Path

    from kinteach import api
    from kinteach.demo.sources import read_sources

    cols = [c.strip() for c in columns.split(",")] if columns else None
    with incomplete_logs() as incomplete:
        data, frame = read_sources(demos, cols, frame=frame, topic=topic, robot=robot)
    prim, report = api.learn_with_report(
        data,
        states=n_states,
        gaussians=n_gaussians,
        seed=seed,
        name=name or (Path(output).stem if output != "-" else "primitive"),
        frame=frame,
        units=[u.strip() for u in units.split(",")] if units else None,
        time=time_mode,
        blend=blend,
    )
    sha = api.save_primitive(prim, output, force=force)
    fell = f", likelihood fell at iteration {report.fall_iteration}" if report.fell else ""
    summary = {
        "output": output,
        "content_sha256": sha,
        "states": n_states,
        "gaussians": n_gaussians,
        "time": time_mode,
        "blend": blend,
        "demos": len(data),
        "dims": list(prim.dims),
        "iterations": report.iterations,
        "converged": report.converged,
        "likelihood_fell": report.fell,
        "log_likelihood": report.log_likelihoods[-1] if report.log_likelihoods else None,
        "truncated": incomplete["truncated"],
    }
    if as_json:
        emit_json(summary)
    else:
        say(
            f"learned {output}: {n_states} states x {n_gaussians} gaussian(s) over "
            f"{','.join(prim.dims)} from {len(data)} demos on {time_mode} time, "
            f"{report.iterations} EM iterations "
            f"({'converged' if report.converged else 'not converged'}{fell}), sha {sha[:12]}"
        )
