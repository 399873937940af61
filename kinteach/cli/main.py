"""Entry point: a lazily loaded click group and the mapping of errors to exit codes."""

from __future__ import annotations

import importlib
import os
import signal
import sys

# The 1 kHz loops call LAPACK on 7x7..19x19 matrices, where OpenBLAS's thread start-up costs
# about 2x per call on 2 cores (measured: dgesdd 13.4 vs 6.9 us). Set before numpy is imported;
# a user's explicit setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# MuJoCo picks its GL backend when first imported; without a display only EGL renders offscreen.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import click

from kinteach import __version__
from kinteach.errors import KinteachError

# command name -> "module:attribute"; modules are imported only when the command is used.
COMMANDS: dict[str, tuple[str, str]] = {
    "learn": ("kinteach.cli.learn:learn", "Batch-learn a motion primitive from demonstrations."),
    "generate": ("kinteach.cli.generate:generate", "Write a trajectory, its variance and tube."),
    "refine": ("kinteach.cli.refine:refine", "Refine a primitive with one new demonstration."),
    "show": ("kinteach.cli.show:show", "Show a primitive's parameters and lineage."),
    "plot": ("kinteach.cli.plot:plot", "Draw primitives, demonstrations and runs."),
    "demos": ("kinteach.cli.demos:demos", "Synthesize example demonstrations."),
    "run": ("kinteach.cli.run:run", "Run a primitive on a simulated robot, closed loop."),
    "inspect": ("kinteach.cli.inspect:inspect_cmd", "Summarize a run log."),
    "retarget": ("kinteach.cli.retarget:retarget", "Retarget motion-capture markers to a robot."),
    "experiment": ("kinteach.cli.experiment:experiment", "Reproduce the papers' experiments."),
    "robots": ("kinteach.cli.robots:robots", "List the robots that run by name, with frames."),
}


class KinteachClickError(click.ClickException):
    """A KinteachError shown as one line with its exit code."""

    def __init__(self, error: KinteachError) -> None:
        super().__init__(str(error).splitlines()[0] if str(error) else type(error).__name__)
        self.exit_code = error.exit_code

    def show(self, file=None) -> None:  # noqa: ANN001 - click's signature
        click.echo(f"kinteach: error: {self.format_message()}", err=True)


class OneLineUsageError(click.UsageError):
    """A click usage error (bad option, missing file, ...) shown as one line, exit 2."""

    def __init__(self, error: click.UsageError) -> None:
        command = error.ctx.command_path if error.ctx is not None else "kinteach"
        message = " ".join(error.format_message().split())  # click's messages may wrap
        super().__init__(f"{message} (see {command} --help)", ctx=error.ctx)

    def show(self, file=None) -> None:  # noqa: ANN001 - click's signature
        click.echo(f"kinteach: error: {self.format_message()}", err=True)


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        target, _ = COMMANDS[cmd_name]
        module_name, attr = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as e:
            if e.name == module_name:
                return None  # a command of a later stage that is not built yet
            raise
        return getattr(module, attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][1]) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def invoke(self, ctx: click.Context):  # noqa: ANN201 - click's signature
        try:
            return super().invoke(ctx)
        except KinteachError as e:
            raise KinteachClickError(e) from e
        except click.UsageError as e:
            if isinstance(e, OneLineUsageError):
                raise
            raise OneLineUsageError(e) from e


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="kinteach")
def cli() -> None:
    """Teach robots by touch: learn HMM motion primitives from demonstrations, run them on a
    simulated robot while a scripted teacher pushes it, and refine them from what was taught.

    \b
    Example, the whole loop on the shipped robot and demos:
      kinteach learn demos/pick/*.csv --states 7 -o pick.json
      kinteach generate pick.json -o pick_traj.csv
      kinteach refine pick.json demos/pick_new_goal/demo_00.csv --eta 0.6 -o pick.r2.json

    Exit codes: 0 ok, 2 bad input, 3 simulation diverged, 4 a --fail-if gate failed, 1 a bug.
    """


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM handler: unwind like Ctrl-C, so temp files are removed and a run log is closed
    with status "interrupted" (the default handler kills the process where it stands)."""
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point."""
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)
    try:
        cli.main(args=argv, prog_name="kinteach", standalone_mode=True)
    except KeyboardInterrupt:  # pragma: no cover - click handles most of these
        click.echo("kinteach: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":  # pragma: no cover
    main()
