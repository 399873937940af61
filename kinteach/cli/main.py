"""Entry point: a lazily loaded click group and the mapping of errors to exit codes."""

from __future__ import annotations

import contextlib
import errno
import importlib
import os
import signal
import sys

# The 1 kHz loops call LAPACK on 7x7..19x19 matrices, where OpenBLAS's thread start-up costs
# about 2x per call on 2 cores (measured: dgesdd 13.4 vs 6.9 us). Set before numpy is imported;
# a user's explicit setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import click

from kinteach.cli.signals import caused_by_interrupt, install_handlers, interrupted_code
from kinteach.errors import KinteachError
from kinteach.version import __version__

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
    "sweep": ("kinteach.cli.sweep:sweep", "Run a grid of runs on a local pool or a Dask cluster."),
    "render": ("kinteach.cli.render:render", "Replay a run log as a video or a strip of frames."),
    "robots": ("kinteach.cli.robots:robots", "List the robots that run by name, with frames."),
}

# MuJoCo picks its GL backend when first imported, and without a display only EGL renders
# offscreen: the commands that render get MUJOCO_GL=egl (unless set) before their modules load.
# The others do not: with it, `import mujoco` also imports PyOpenGL's EGL (~50 ms of start-up).
RENDERING_COMMANDS = ("experiment", "render")


class KinteachClickError(click.ClickException):
    """A KinteachError shown as one line with its exit code."""

    exit_code: int  # the error's (click's class attribute is 1)

    def __init__(self, error: KinteachError) -> None:
        super().__init__(str(error).splitlines()[0] if str(error) else type(error).__name__)
        self.exit_code = error.exit_code

    def show(self, file=None) -> None:
        click.echo(f"kinteach: error: {self.format_message()}", err=True)


class OneLineUsageError(click.UsageError):
    """A click usage error (bad option, missing file, ...) shown as one line, exit 2."""

    def __init__(self, error: click.UsageError) -> None:
        command = error.ctx.command_path if error.ctx is not None else "kinteach"
        message = " ".join(error.format_message().split())  # click's messages may wrap
        super().__init__(f"{message} (see {command} --help)", ctx=error.ctx)

    def show(self, file=None) -> None:
        click.echo(f"kinteach: error: {self.format_message()}", err=True)


class StdoutError(click.ClickException):
    """stdout cannot be written (closed, full, a broken pipe): one line, exit 2."""

    exit_code = 2

    def __init__(self, error: OSError) -> None:
        super().__init__(f"cannot write to stdout: {error.strerror or error}")

    def show(self, file=None) -> None:
        click.echo(f"kinteach: error: {self.format_message()}", err=True)
        _silence_stdout()


class _ClosedStdout:
    """sys.stdout when fd 1 was closed at start (``>&-``): every write fails with EBADF, so a
    command that prints reports it (exit 2) and one that does not is unaffected."""

    encoding = "utf-8"

    @property
    def buffer(self) -> _ClosedStdout:
        return self

    def write(self, data: object) -> int:
        raise OSError(errno.EBADF, "stdout is closed")

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def fileno(self) -> int:
        raise OSError(errno.EBADF, "stdout is closed")


def _guard_closed_stdout() -> None:
    """Keep fd 1 taken (by /dev/null, so no output file gets it) and writes failing."""
    if sys.stdout is not None:
        return
    with contextlib.suppress(OSError):
        fd = os.open(os.devnull, os.O_WRONLY)
        if fd != 1:
            os.dup2(fd, 1)
            os.close(fd)
    sys.stdout = _ClosedStdout()  # type: ignore[assignment]


class LazyGroup(click.Group):
    """A group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        target, _ = COMMANDS[cmd_name]
        module_name, attr = target.split(":")
        if cmd_name in RENDERING_COMMANDS and not os.environ.get("DISPLAY"):
            os.environ.setdefault("MUJOCO_GL", "egl")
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

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KinteachError as e:
            raise KinteachClickError(e) from e
        except OSError as e:  # before click's own EPIPE handling (exit 1)
            if isinstance(e, BrokenPipeError) or e.errno in STDOUT_ERRNOS:
                raise StdoutError(e) from e
            raise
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


STDOUT_ERRNOS = {errno.EPIPE, errno.ENOSPC, errno.EBADF, errno.EDQUOT, errno.EFBIG, errno.EIO}


def _silence_stdout() -> None:
    """Point fd 1 at /dev/null so the interpreter's last flush cannot fail again."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def _ignore_signals() -> None:
    """Once the outcome is decided, a late Ctrl-C or SIGTERM no longer changes it."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(ValueError, OSError):
            signal.signal(sig, signal.SIG_IGN)


def run_cli(argv: list[str] | None = None) -> int:
    """Run the command line; the exit code (docs/design.md 3.1): KinteachErrors their own, usage
    errors and an unwritable stdout (closed, full, a broken pipe) 2, SIGINT 130, SIGTERM 143
    at any moment, anything else a bug (1, with its traceback)."""
    _guard_closed_stdout()
    try:
        try:
            rv = cli.main(args=argv, prog_name="kinteach", standalone_mode=False)
            try:
                sys.stdout.flush()
            except OSError as e:
                raise StdoutError(e) from e
        except click.exceptions.Abort as e:  # click's wrapper of KeyboardInterrupt
            _ignore_signals()
            click.echo("kinteach: interrupted", err=True)
            return interrupted_code(e)
        except KeyboardInterrupt as e:
            _ignore_signals()
            click.echo("kinteach: interrupted", err=True)
            return interrupted_code(e)
        except click.ClickException as e:
            _ignore_signals()
            e.show()
            return e.exit_code
        except Exception as e:
            if not caused_by_interrupt(e):
                raise
            _ignore_signals()
            click.echo("kinteach: interrupted", err=True)
            return interrupted_code(e)
        _ignore_signals()
        return rv if isinstance(rv, int) else 0
    except KeyboardInterrupt as e:  # a signal while the outcome was being reported
        return interrupted_code(e)


def main(argv: list[str] | None = None) -> None:
    """Entry point (after ``kinteach.cli.entry`` set the signal handlers)."""
    install_handlers()
    code = run_cli(argv)
    with contextlib.suppress(OSError, ValueError, AttributeError):
        sys.stdout.flush()
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
