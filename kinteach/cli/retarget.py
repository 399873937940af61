"""``kinteach retarget``: motion-capture markers to a robot demonstration by marker control.

``kinteach retarget MARKERS.csv --robot R -o DEMO.csv|DEMO.mcap`` retargets a marker file;
``kinteach retarget dancer -o MARKERS.csv`` writes the synthetic dancer ([Lee2011] VI's dance).
"""

from __future__ import annotations

import click

from kinteach.cli.options import (
    emit_json,
    file_option,
    force_option,
    json_option,
    output_option,
    say,
)

DEFAULT = "markers"


class _DefaultGroup(click.Group):
    """A group whose first argument, when it is not a subcommand, goes to ``markers``."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = [DEFAULT, *args]
        return super().parse_args(ctx, args)


@click.group(cls=_DefaultGroup)
def retarget() -> None:
    """Retarget motion-capture markers to a robot by marker control ([Lee2011] Sec. III).

    \b
    Example, the shipped dance (seed 001 VI):
      kinteach retarget dancer --seed 0 -o demos/dance/markers.csv
      kinteach retarget demos/dance/markers.csv --robot justin19 -o demos/dance/observational.csv
      kinteach learn demos/dance/observational.csv --states 10 \\
          --columns r_hand.x,r_hand.y,r_hand.z -o dance.json

    MARKERS: CSV of t [s] then <marker>_x,<marker>_y,<marker>_z [m] (z up, facing +x); markers
    pelvis, chest, head, r_elbow, r_hand, l_elbow, l_hand for the default justin19 mapping.
    """


@retarget.command(DEFAULT)
@click.argument("markers_path", metavar="MARKERS", type=click.Path(dir_okay=False))
@click.option(
    "--robot", "robot_spec", default="justin19", show_default=True, help="Robot name or URDF path."
)
@file_option(
    "--mapping",
    "mapping_path",
    help_text="Marker mapping TOML (default: the robot's shipped mapping).",
)
@output_option("Demonstration to write: .csv (columns) or .mcap (kinteach run log).")
@force_option
@json_option
def markers(markers_path, robot_spec, mapping_path, output, force, as_json) -> None:
    """Retarget MARKERS to the robot: virtual springs from the markers to the robot's points
    act on its floating-base upper body; the joint motion and the frames it gives on the fixed
    base are written as a demonstration (columns t, joints [rad], <frame>.x/y/z [m],
    <frame>.rx/ry/rz [rad], base.* = the floating base).

    \b
    Example:
      kinteach retarget demos/dance/markers.csv --robot justin19 -o dance_demo.csv
      kinteach retarget my_capture.csv --mapping my_map.toml -o dance_run.mcap  # illustrative
    """
    from kinteach.retarget.job import retarget_file

    summary = retarget_file(markers_path, robot_spec, mapping_path, output, force=force)
    if as_json:
        emit_json(summary)
    else:
        say(
            f"retargeted {summary['samples']} samples to {output}: marker error median "
            f"{summary['marker_error_median_m']:.3f} m, max {summary['marker_error_max_m']:.3f} m"
        )


@retarget.command("dancer")
@output_option("Marker CSV to write.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed (noise, tremor).")
@click.option("--duration", type=float, default=9.0, show_default=True, help="Length [s].")
@click.option("--rate", type=float, default=100.0, show_default=True, help="Sample rate [Hz].")
@force_option
def dancer(output, seed, duration, rate, force) -> None:
    """Write the synthetic dancer's markers: seed 001's dance (right hand sweeping in front of
    the face, left hand circling, trunk turning) by a human of other proportions than justin19
    (short trunk and arms, long neck; see kinteach.demo.dance).

    \b
    Example:
      kinteach retarget dancer --seed 0 -o demos/dance/markers.csv
    """
    from kinteach.retarget.job import write_dancer

    n = write_dancer(output, seed=seed, duration=duration, rate=rate, force=force)
    say(f"wrote {n} samples of the dancer's markers to {output}")
