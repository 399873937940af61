"""The console script's first code: signal handlers before any import, then the CLI.

``kinteach`` (and ``python -m kinteach``) start here so that SIGINT and SIGTERM give their exit
codes (130, 143) at every moment, start-up included: the handlers are set before click and the
commands are imported, and an interrupt that lands during those imports ends the process with
the same code and one line instead of a traceback. (Before this module runs, in the
interpreter's own start-up, the default dispositions apply: SIGTERM kills the process, which
shells report as 143, and SIGINT as 130.)
"""

from __future__ import annotations

import sys

try:
    from kinteach.cli.signals import (
        EXIT_SIGINT,
        EXIT_SIGTERM,
        Terminated,
        caused_by_interrupt,
        install_handlers,
        interrupt,
        interrupted_code,
        terminate,
    )
    from kinteach.cli.startup import own_process
except KeyboardInterrupt:  # Ctrl-C while the handlers themselves import: the same one line
    sys.stderr.write("kinteach: interrupted\n")
    sys.exit(130)

__all__ = [
    "EXIT_SIGINT",
    "EXIT_SIGTERM",
    "Terminated",
    "caused_by_interrupt",
    "install_handlers",
    "interrupt",
    "interrupted_code",
    "main",
    "terminate",
]


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point."""
    install_handlers()
    own_process()  # this process is the console script's: kinteach.cli.startup
    try:
        from kinteach.cli.main import main as cli_main
    except Exception as e:
        if not caused_by_interrupt(e):
            raise
        sys.stderr.write("kinteach: interrupted\n")
        sys.exit(interrupted_code(e))
    except KeyboardInterrupt as e:
        sys.stderr.write("kinteach: interrupted\n")
        sys.exit(interrupted_code(e))
    cli_main(argv)
