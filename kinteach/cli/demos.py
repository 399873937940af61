"""``kinteach demos``: synthesize example demonstrations."""

from __future__ import annotations

import click

from kinteach.cli.options import folder_output_option
from kinteach.errors import InputError


def _point(ctx: click.Context, param: click.Parameter, value: str | None):
    """Parse ``X,Y,Z`` (metres) into a tuple of 3 floats."""
    if value is None:
        return None
    try:
        p = tuple(float(v) for v in value.split(","))
    except ValueError:
        p = ()
    if len(p) != 3:
        raise InputError(f"--{param.name} must be X,Y,Z in metres (3 numbers), got {value!r}")
    return p


@click.group()
def demos() -> None:
    """Synthesize example demonstrations (CSV files of t, x, y, z)."""


@demos.command("synth")
@click.option(
    "--kind",
    type=click.Choice(["pick", "p2p"]),
    default="pick",
    show_default=True,
    help="pick: seed 000's pick-and-place (lift, move, lower); p2p: start to goal.",
)
@click.option("--count", type=int, default=5, show_default=True, help="Number of demos.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option("--start", callback=_point, help="Start X,Y,Z [m] (pick: -0.25,-0.45,0.15).")
@click.option("--goal", callback=_point, help="Goal X,Y,Z [m] (pick: -0.6,0.14,0.027).")
@click.option("--rate", type=float, default=100.0, show_default=True, help="Sample rate [Hz].")
@folder_output_option("Folder for demo_00.csv, demo_01.csv, ... (created if missing).")
@click.option("--force", is_flag=True, help="Overwrite existing demo files.")
def synth(kind, count, seed, start, goal, rate, out_dir, force) -> None:
    """Write COUNT synthetic human demonstrations of a point-to-point motion.

    Each demo lasts 8-12 s at --rate Hz, with a minimum-jerk speed profile (random asymmetry,
    sometimes a short hesitation), a gentle bow through a via point, 8-12 Hz tremor under 1 mm
    and 0.1 mm sensor noise; start and goal spread by a few mm. Demo i depends only on --seed
    and i, and the same command writes the same bytes.

    \b
    Example, the shipped sets:
      kinteach demos synth --kind pick --count 10 --seed 0 -o demos/pick/
      kinteach demos synth --kind pick --goal -0.5,0.006,0.027 --count 3 --seed 1 \\
          -o demos/pick_new_goal/
      kinteach demos synth --kind p2p --start 0.4,0,0.4 --goal 0.4,0.3,0.2 -o my_demos/
    """
    from kinteach.demo.synth import PICK_GOAL, PICK_START, SynthSpec, write_demo_set

    if kind == "p2p" and (start is None or goal is None):
        raise InputError("--kind p2p needs --start X,Y,Z and --goal X,Y,Z")
    try:
        spec = SynthSpec(kind=kind, start=start or PICK_START, goal=goal or PICK_GOAL, rate=rate)
    except ValueError as e:
        raise InputError(str(e)) from e
    paths = write_demo_set(spec, out_dir, count=count, seed=seed, force=force)
    click.echo(f"kinteach: wrote {len(paths)} {kind} demos to {out_dir}", err=True)
