"""``kinteach generate``: write a primitive's trajectory with its variance and tube."""

from __future__ import annotations

import click

from kinteach.cli.options import force_option, method_option, output_option, say


@click.command()
@click.argument("primitive", type=click.Path(dir_okay=False))
@output_option("CSV to write: t, the dims, var_<dim>, tube_<dim> ('-' for stdout).")
@method_option("continuous: seed 001 IV-B; duration: seed 000 III-A.")
@click.option(
    "--dt", type=float, default=None, help="Sample period in s (default: the primitive's)."
)
@click.option(
    "--epsilon",
    type=float,
    default=0.0,
    show_default=True,
    help="Minimum tube allowance epsilon in the dims' units (seed 001 eq. 4).",
)
@click.option(
    "--blend",
    type=click.Choice(["smooth", "eq1"]),
    default=None,
    help="Override the primitive's own blend: smooth, or [Lee2011] eq. 1 as printed.",
)
@force_option
def generate(primitive, output, method, dt, epsilon, blend, force):
    """Generate the smooth trajectory of PRIMITIVE with its conditional variance and tube radius.

    \b
    Example:
      kinteach generate primitives/pick.json -o pick_traj.csv --method continuous
    """
    from kinteach import api
    from kinteach.fileio import atomic_write
    from kinteach.primitive.ops import trajectory_csv

    prim = api.load_primitive(primitive)
    traj = api.generate(prim, method=method, dt=dt, epsilon=epsilon, blend=blend)
    atomic_write(output, trajectory_csv(prim, traj), force=force)
    if output != "-":
        std = float((traj.var.max()) ** 0.5)
        say(
            f"generated {output}: {len(traj.t)} samples over {traj.t[-1]:.3f} s ({method}), "
            f"max conditional std {std:.4g}"
        )
