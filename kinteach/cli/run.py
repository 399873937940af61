"""``kinteach run``: a primitive on a simulated robot, closed loop, with a scripted teacher."""

from __future__ import annotations

import os
import sys

import click

from kinteach.cli.options import (
    emit_json,
    file_option,
    force_option,
    json_option,
    method_option,
    output_option,
    say,
)
from kinteach.cli.startup import setting_up
from kinteach.errors import InputError


def _pairs(values: tuple[str, ...], flag: str, form: str, example: str) -> list[tuple[str, str]]:
    """A repeatable ``NAME=VALUE`` flag's values as ``[(name, value)]``; InputError naming
    ``form`` (``"NAME=LINK"``) and an ``example`` for a value that is not one."""
    out = []
    for p in values:
        name, sep, value = p.partition("=")
        if not sep or not name or not value:
            raise InputError(f"{flag} expects {form} (e.g. {example}), got {p!r}")
        out.append((name, value))
    return out


def _demo_outputs(demo_out, ns_out, pairs, nullspace, output) -> list[tuple[str | None, str]]:
    """``[(frame or None = the primitive's, path)]`` of the demo CSVs asked for, checked."""
    outs: list[tuple[str | None, str]] = []
    if demo_out is not None:
        outs.append((None, demo_out))
    if ns_out is not None:
        if nullspace is None:
            raise InputError("--nullspace-demo-out needs --nullspace", path=ns_out)
        outs.append(("<nullspace>", ns_out))
    outs += _pairs(pairs, "--frame-demo-out", "FRAME=FILE", "elbow=elbow.csv")
    seen = {os.path.abspath(output)} if output != "-" else set()
    for frame, path in outs:
        if path == "-" or os.path.abspath(path) in seen:
            raise InputError("each demo output needs its own file name", path=path)
        seen.add(os.path.abspath(path))
        if frame is not None and output == "-":
            raise InputError("a frame's demo is read back from the run log: use -o FILE", path=path)
    return outs


def _progress_wanted() -> bool:
    return sys.stderr.isatty() and not os.environ.get("CI")


def _one_line(result, output: str) -> str:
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
    warns = s.get("warnings") or []
    if warns:
        obst += f"; {len(warns)} warning(s), first at {warns[0]['t']:.2f} s: {warns[0]['message']}"
    return (
        f"run {s['status']}: {s['duration_s']:.3f} s sim ({s['steps']} steps) at "
        f"{s['realtime_factor']:.1f}x real time; {errs}{inter}{obst}; log {where}"
    )


@click.command()
@click.option(
    "--robot",
    required=True,
    metavar="NAME|PATH",
    help="Shipped robot (lwr4, justin19), a named robot of example-robot-data (panda, ur5, ...: "
    "kinteach robots list), a robot folder or a URDF file.",
)
@click.option(
    "--package-dir",
    "package_dir_pairs",
    multiple=True,
    metavar="NAME=DIR",
    help="Folder of ROS package NAME for the URDF's package:// meshes (repeatable; searched "
    "before the URDF's ancestor folders, ROS_PACKAGE_PATH and AMENT_PREFIX_PATH).",
)
@click.option(
    "--primitive",
    required=True,
    type=click.Path(dir_okay=False),
    help="Primitive JSON driving its frame (dims x, y, z in m).",
)
@file_option(
    "--nullspace",
    help_text="A second primitive for another frame (e.g. the elbow), below the EE task.",
)
@click.option(
    "--controller",
    required=True,
    type=click.Choice(["ttc", "tube", "impedance", "position"]),
    help="Controller: TTC, refinement tube, Cartesian impedance, joint position.",
)
@file_option("--teach-script", help_text="Teach script TOML (scripted forces and guiding hands).")
@file_option(
    "--scene", help_text="Scene TOML with [[obstacle]] entries; clearances go into the summary."
)
@click.option(
    "--duration",
    type=click.FloatRange(min=0.0, min_open=True, max=1e5),
    default=None,
    help="Sim time in s. Default: the primitive's generated duration + 1.0 s settling.",
)
@output_option("Run log (MCAP) to write; '-' streams it to stdout (then --json is refused).")
@file_option(
    "--demo-out",
    help_text="Also write the taught motion (t, x, y, z, interaction) as CSV at the log rate "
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
@file_option(
    "--controller-config",
    help_text="TOML of controller options (TTC: f_i, f_s, admittance, ttc_order, ttc_settling, "
    "hysteresis, force_filter, dwell, release, latch, position_gain, orientation_gain, "
    "interaction, wait_for_touch, goal_position; tube: zeta, omega_floor, damping_every, eps_t, "
    "eps_r, "
    "position_frames, tube, [frames.NAME] tables with kind, k0_t, kl_t, Fmax_t, delta_t, "
    "k0_r, kl_r, Fmax_r, delta_r); the flags below win over it.",
)
@click.option(
    "--tube",
    "tube_radii",
    multiple=True,
    metavar="FRAME=DT[,DR]",
    help="Tube: override a frame's tube radius, translation m and/or rotation rad "
    "(repeatable; 'inf' = no wall), e.g. --tube r_elbow=0.12 --tube torso=,0.005.",
)
@click.option(
    "--f-i", "f_i", type=float, default=None, help="TTC: T_ic insertion threshold, N (5)."
)
@click.option(
    "--f-s", "f_s", type=float, default=None, help="TTC: priority switch threshold, N (15)."
)
@click.option(
    "--admittance", type=float, default=None, help="TTC: c of xdot_ic = c f_e, m/(N s) (0.005)."
)
@click.option(
    "--ttc-order", type=int, default=None, help="TTC: order s of the weights' dynamics (1)."
)
@click.option(
    "--ttc-settling", type=float, default=None, help="TTC: settling time of a transition, s (0.3)."
)
@click.option(
    "--interaction",
    type=click.Choice(["along_force", "full"]),
    default=None,
    help="TTC: reading of xdot_ic = c f_e: along_force (default) commands the contact point's "
    "speed along the push only; full also holds it still across the push.",
)
@click.option(
    "--wait-for-touch",
    type=click.Choice(["none", "start", "goal", "both"]),
    default=None,
    help="TTC: set the grasp (start) and/or release (goal) position by touch: the robot waits, "
    "compliant, until the teacher has moved the end effector there and let go.",
)
@method_option(
    "Generation of the reference, as `kinteach generate --method`: continuous ([Lee2011] "
    "IV-B) or duration ([Saveriano2015] III-A; single-frame primitives).",
)
@file_option(
    "--nullspace-demo-out",
    help_text="Also write the null-space frame's motion (t, x, y, z, interaction) as CSV (needs "
    "--nullspace and -o FILE).",
)
@click.option(
    "--frame-demo-out",
    "frame_demo_pairs",
    multiple=True,
    metavar="FRAME=FILE",
    help="Also write any logged frame's motion as CSV, e.g. elbow=elbow.csv (repeatable; "
    "needs -o FILE).",
)
@force_option
@json_option
def run(
    robot,
    package_dir_pairs,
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
    controller_config,
    tube_radii,
    f_i,
    f_s,
    admittance,
    ttc_order,
    ttc_settling,
    interaction,
    wait_for_touch,
    method,
    nullspace_demo_out,
    frame_demo_pairs,
    force,
    as_json,
):
    """Run PRIMITIVE on a simulated robot (MuJoCo + Pinocchio, 1 kHz) and log it to MCAP.

    The robot starts at rest at the primitive's start (IK from its home configuration, frame
    orientation as at home). Logged at --log-rate: joint states, frame poses and references,
    applied and estimated forces, the interaction mask (applied force above 5 N); /tf for every
    link at 25 Hz (or --log-rate if lower). Exit codes: 0 ok, 2 bad input (no file written),
    3 diverged (log kept, status "diverged"), 4 a --fail-if gate held, 130 Ctrl-C (log kept,
    status "interrupted").

    \b
    Example:
      kinteach run --robot lwr4 --primitive primitives/pick.json --controller impedance \\
          --teach-script teach/ee_push_20N.toml -o r1.mcap --demo-out r1.csv \\
          --json --fail-if 'frames.ee.error_max_m > 0.2' > r1.json
    Illustrative (primitives you make; the experiments build such ones):
      kinteach run --robot panda --primitive my_panda_move.json --controller ttc -o p.mcap
      kinteach run --robot lwr4 --primitive pick.json --nullspace elbow.json --controller ttc \\
          --f-s 15 --teach-script teach/forearm_push.toml -o r1.mcap --demo-out ee.csv \\
          --nullspace-demo-out elbow.csv
      kinteach run --robot justin19 --primitive hold.json --controller tube \\
          --controller-config tube.toml --tube r_elbow=0.12 --tube torso=,0.005 \\
          --teach-script teach/b_tube_elbow_push.toml --duration 5 -o tube.mcap

    Demo CSVs carry the frame's own interaction mask (teacher force at that frame > 5 N).
    """
    with setting_up():  # the imports and the set-up, the garbage collector paused
        from kinteach.errors import DivergenceError
        from kinteach.fileio import check_output_path
        from kinteach.record import open_run_log
        from kinteach.sim.config import RunConfig, RunResult, load_controller_config
        from kinteach.sim.loop import simulate
        from kinteach.sim.setup import prepare
        from kinteach.sim.taught import taught_frame, write_taught_csv

        gates = _parse_gates(fail_if)
        flags = {"f_i": f_i, "f_s": f_s, "admittance": admittance, "ttc_order": ttc_order,
                 "ttc_settling": ttc_settling, "interaction": interaction,
                 "wait_for_touch": wait_for_touch}  # fmt: skip
        given = [k for k, v in flags.items() if v is not None]
        if given and controller != "ttc":
            flag = "--" + given[0].replace("_", "-")
            raise InputError(f"{flag} applies to --controller ttc only")
        if tube_radii and controller != "tube":
            raise InputError("--tube applies to --controller tube only")
        flags["tube"] = ";".join(tube_radii) or None  # the flag replaces a config's `tube`
        options = load_controller_config(controller_config, controller, flags)
        demo_outs = _demo_outputs(demo_out, nullspace_demo_out, frame_demo_pairs, nullspace, output)
        if output == "-" and as_json:
            raise InputError("-o - streams the log to stdout, which --json also needs; drop one")
        if output != "-":
            check_output_path(output, force=force)
        for _frame, path in demo_outs:
            check_output_path(path, force=force)
        frames = _pairs(frame_pairs, "--frame", "NAME=LINK", "ee=tool0")
        example = "my_robot=./src/my_robot"
        package_dirs = _pairs(package_dir_pairs, "--package-dir", "NAME=DIR", example)
        try:
            config = RunConfig(
                robot=robot,
                primitive=primitive,
                controller=controller,
                frames=dict(frames),
                package_dirs=dict(package_dirs),
                nullspace=nullspace,
                teach_script=teach_script,
                scene=scene,
                duration=duration,
                log_rate=log_rate,
                controller_options=options,
                method=method,
            )
        except ValueError as e:  # an out-of-range --duration or --log-rate
            raise InputError(_flag_message(str(e))) from None
        try:
            setup = prepare(config)
        except InputError as e:  # e.g. an unreachable path from IK, which knows no file names
            if e.path is not None or "primitive" in str(e):
                raise
            raise InputError(f"{e} (primitive {primitive}, robot {robot})") from None
    for note in setup.robot.notes:  # what loading repaired, completed, locked or defaulted
        say(f"kinteach: robot {setup.robot.name}: {note}")
    target = sys.stdout.buffer if output == "-" else output
    try:
        with open_run_log(
            target, force=force, metadata=setup.metadata, urdf_text=setup.robot.urdf_text
        ) as log:
            result = _simulate_with_progress(simulate, setup, log)
    except DivergenceError as e:
        if as_json and isinstance(e.result, RunResult):
            emit_json(e.result.summary)
        raise
    except KeyboardInterrupt as e:
        from kinteach.cli.entry import interrupted_code

        say(f"kinteach: interrupted; the log ({output}) was closed with status 'interrupted'")
        raise click.exceptions.Exit(interrupted_code(e)) from None
    for frame, path in demo_outs:
        if frame == "<nullspace>":
            frame = setup.driven[1].name
            cols = tuple(setup.driven[1].primitive.dims)
        else:
            cols = ()
        taught = taught_frame(result, frame, log_path=output, columns=cols)
        write_taught_csv(taught, path, force=force)
    if as_json:
        emit_json(result.summary)
    else:
        say(_one_line(result, output))
    if gates:
        from kinteach.gates import check_gates

        check_gates(gates, result.summary)


def _parse_gates(fail_if: tuple[str, ...]) -> list:
    """The ``--fail-if`` gates, parsed before the run (kinteach.gates is imported only when one
    is given: a run without gates starts faster)."""
    if not fail_if:
        return []
    from kinteach.gates import parse_gate

    return [parse_gate(g) for g in fail_if]


def _flag_message(text: str) -> str:
    """A RunConfig message in the flags' names (``RunConfig.duration`` -> ``--duration``)."""
    return text.replace("RunConfig.log_rate", "--log-rate").replace(
        "RunConfig.duration", "--duration"
    )


def _simulate_with_progress(simulate, setup, log):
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
