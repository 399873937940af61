"""``kinteach run``: a primitive on a simulated robot, closed loop, with a scripted teacher."""

from __future__ import annotations

import os
import sys

import click

from kinteach.cli.options import emit_json, force_option, json_option, output_option, say
from kinteach.errors import InputError


def _frames(pairs: tuple[str, ...]) -> dict[str, str]:
    out: dict[str, str] = {}
    for p in pairs:
        name, sep, link = p.partition("=")
        if not sep or not name or not link:
            raise InputError(f"--frame expects NAME=LINK (e.g. ee=tool0), got {p!r}")
        out[name] = link
    return out


def _progress_wanted() -> bool:
    return sys.stderr.isatty() and not os.environ.get("CI")


def _one_line(result, output: str) -> str:  # noqa: ANN001
    s = result.summary
    errs = "; ".join(
        f"{n} error max {v['error_max_m'] * 1e3:.2f} mm rms {v['error_rms_m'] * 1e3:.2f} mm"
        for n, v in s["frames"].items()
    )
    inter = f"; {len(s['interaction'])} interaction window(s)" if s["interaction"] else ""
    obst = "".join(
        f"; {n} clearance {v['min_clearance_m'] * 1e3:.1f} mm{' COLLIDED' if v['collided'] else ''}"
        for n, v in s["obstacles"].items()
    )
    where = "stdout" if output == "-" else output
    return (
        f"run {s['status']}: {s['duration_s']:.3f} s sim ({s['steps']} steps) at "
        f"{s['realtime_factor']:.1f}x real time; {errs}{inter}{obst}; log {where}"
    )


@click.command()
@click.option(
    "--robot",
    required=True,
    metavar="NAME|PATH",
    help="Shipped robot (lwr4, justin19), a robot folder or a URDF file.",
)
@click.option(
    "--primitive",
    required=True,
    type=click.Path(dir_okay=False),
    help="Primitive JSON driving its frame (dims x, y, z in m).",
)
@click.option(
    "--nullspace",
    type=click.Path(dir_okay=False),
    default=None,
    help="A second primitive for another frame (e.g. the elbow), below the EE task.",
)
@click.option(
    "--controller",
    required=True,
    type=click.Choice(["ttc", "tube", "impedance", "position"]),
    help="Controller: TTC, refinement tube, Cartesian impedance, joint position.",
)
@click.option(
    "--teach-script",
    type=click.Path(dir_okay=False),
    default=None,
    help="Teach script TOML (scripted forces and guiding hands).",
)
@click.option(
    "--scene",
    type=click.Path(dir_okay=False),
    default=None,
    help="Scene TOML with [[obstacle]] entries; clearances go into the summary.",
)
@click.option(
    "--duration",
    type=click.FloatRange(min=0.0, min_open=True, max=1e5),
    default=None,
    help="Sim time in s. Default: the primitive's generated duration + 1.0 s settling.",
)
@output_option("Run log (MCAP) to write; '-' streams it to stdout (then --json is refused).")
@click.option(
    "--demo-out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Also write the taught motion (t, x, y, z, interaction) as CSV at the log rate "
    "(only when the run completes).",
)
@click.option(
    "--frame",
    "frame_pairs",
    multiple=True,
    metavar="NAME=LINK",
    help="Map a semantic frame to a URDF link (repeatable), for URDFs without robot.toml.",
)
@click.option(
    "--fail-if",
    "fail_if",
    multiple=True,
    metavar="EXPR",
    help="Exit 4 when EXPR holds on the summary, e.g. 'frames.ee.error_max_m > 0.003' "
    "(repeatable; paths, < <= > >= == !=, numbers, and/or).",
)
@click.option(
    "--log-rate",
    type=click.FloatRange(min=0.0, min_open=True, max=1000.0),
    default=100.0,
    show_default=True,
    help="Rate of the logged topics in Hz.",
)
@force_option
@json_option
def run(
    robot,
    primitive,
    nullspace,
    controller,
    teach_script,
    scene,
    duration,
    output,
    demo_out,
    frame_pairs,
    fail_if,
    log_rate,
    force,
    as_json,
):  # noqa: ANN001, ANN201
    """Run PRIMITIVE on a simulated robot (MuJoCo + Pinocchio, 1 kHz) and log it to MCAP.

    The robot starts at rest at the primitive's start (IK from its home configuration, frame
    orientation as at home). Logged at --log-rate: joint states, frame poses and references,
    /tf for every link, applied and estimated forces, the interaction mask (applied force above
    5 N). Exit codes: 0 ok, 2 bad input (no file written), 3 diverged (log kept, status
    "diverged"), 4 a --fail-if gate held, 130 Ctrl-C (log kept, status "interrupted").

    \b
    Example:
      kinteach run --robot lwr4 --primitive primitives/pick.json --controller impedance \\
          --teach-script teach/ee_push_20N.toml -o runs/r1.mcap --demo-out runs/r1.csv \\
          --json --fail-if 'frames.ee.error_max_m > 0.05' > runs/r1.json
    """
    from kinteach.errors import DivergenceError
    from kinteach.fileio import check_output_path
    from kinteach.gates import check_gates, parse_gate
    from kinteach.record import RunLogWriter
    from kinteach.sim.config import RunConfig
    from kinteach.sim.loop import simulate
    from kinteach.sim.setup import prepare
    from kinteach.sim.taught import write_taught_csv

    gates = [parse_gate(g) for g in fail_if]
    if output == "-" and as_json:
        raise InputError("-o - streams the log to stdout, which --json also needs; drop one")
    if output != "-":
        check_output_path(output, force=force)
    if demo_out is not None:
        if demo_out == "-" or os.path.abspath(demo_out) == os.path.abspath(output):
            raise InputError("--demo-out needs its own file name", path=demo_out)
        check_output_path(demo_out, force=force)
    config = RunConfig(
        robot=robot,
        primitive=primitive,
        controller=controller,
        frames=_frames(frame_pairs),
        nullspace=nullspace,
        teach_script=teach_script,
        scene=scene,
        duration=duration,
        log_rate=log_rate,
    )
    setup = prepare(config)
    target = sys.stdout.buffer if output == "-" else output
    try:
        with RunLogWriter(
            target, force=force, metadata=setup.metadata, urdf_text=setup.robot.urdf_text
        ) as log:
            result = _simulate_with_progress(simulate, setup, log)
    except DivergenceError as e:
        if as_json and getattr(e, "result", None) is not None:
            emit_json(e.result.summary)
        raise
    except KeyboardInterrupt:
        say(f"kinteach: interrupted; the log ({output}) was closed with status 'interrupted'")
        raise click.exceptions.Exit(130) from None
    if demo_out is not None:
        write_taught_csv(result.taught, demo_out, force=force)
    if as_json:
        emit_json(result.summary)
    else:
        say(_one_line(result, output))
    check_gates(gates, result.summary)


def _simulate_with_progress(simulate, setup, log):  # noqa: ANN001, ANN202
    if not _progress_wanted() or setup.duration < 2.0:
        return simulate(setup, log)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn("sim"),
        BarColumn(),
        TextColumn("{task.completed:.1f}/{task.total:.1f} s"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task("sim", total=setup.duration)
        return simulate(setup, log, lambda t, T: bar.update(task, completed=t))
