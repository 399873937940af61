"""``kinteach plot``: pictures of primitives, demonstrations and run logs."""

from __future__ import annotations

import click

from kinteach.cli.options import force_option, method_option, output_option, say


@click.command()
@click.argument("inputs", nargs=-1, type=click.Path(dir_okay=False))
@output_option("PNG to write ('-' for stdout).")
@click.option(
    "--demos",
    "demos",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="A demonstration to draw with the primitives (.csv, .npz or a run log .mcap); repeat.",
)
@method_option(
    "How the drawn mean and tube are generated (seed 001 IV-B / seed 000 III-A).",
)
@force_option
def plot(inputs, output, demos, method, force) -> None:
    """Draw INPUTs to a PNG: primitives (.json) with demonstrations (.csv/.npz), or a run (.mcap).

    A primitive picture has one panel per dim against time (demonstrations black dashed, each
    state's 2-sigma Gaussian blue, the generated mean red with its tube shaded) and an x-y panel.
    Several primitives of a lineage are overlaid by revision. A run picture shows tracking,
    applied and estimated force, interaction intervals, TTC weights and tube deviations.

    \b
    Examples:
      kinteach plot primitives/pick.json demos/pick/demo_0[0-4].csv -o pick.png
      kinteach refine primitives/pick.json demos/pick_new_goal/demo_00.csv --eta 0.7 -o pick.r2.json
      kinteach plot primitives/pick.json pick.r2.json --demos demos/pick_new_goal/demo_00.csv \\
          -o lineage.png
      kinteach run --robot lwr4 --primitive primitives/pick.json --controller ttc \\
          --teach-script teach/new_goal.toml -o r1.mcap
      kinteach plot r1.mcap -o r1.png
    """
    from kinteach.plot.inputs import plot_inputs

    what = plot_inputs(inputs, output, demos=demos, method=method, force=force)
    if output != "-":
        say(f"kinteach: drew {what} to {output}")
