"""Exit codes of signals: SIGINT and SIGTERM raised where the program stands, read back as 130
and 143 (``kinteach.cli.entry`` installs the handlers before anything else is imported; the CLI
reads the codes when an interrupt ends a command).
"""

from __future__ import annotations

import signal

EXIT_SIGINT = 130  # 128 + SIGINT, what shells report for Ctrl-C
EXIT_SIGTERM = 143  # 128 + SIGTERM, what shells report for a process ended by SIGTERM


_received: list[int] = []  # the signals that interrupted this process, in order


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program stands so that it unwinds as Ctrl-C does (temp files
    removed, a run log closed with status "interrupted"); exit 143."""


def terminate(signum: int, frame: object) -> None:
    """SIGTERM handler (the default one kills the process where it stands)."""
    _received.append(signum)
    raise Terminated(f"signal {signum}")


def interrupt(signum: int, frame: object) -> None:
    """SIGINT handler: Python's KeyboardInterrupt, remembered."""
    _received.append(signum)
    raise KeyboardInterrupt


def interrupted_code(e: BaseException | None = None) -> int:
    """130 for Ctrl-C, 143 for SIGTERM: by the first signal received (code on the way may
    re-raise the interrupt as a plain KeyboardInterrupt), else by ``e``'s type."""
    if _received:
        return EXIT_SIGTERM if _received[0] == signal.SIGTERM else EXIT_SIGINT
    cause = e if isinstance(e, KeyboardInterrupt) else getattr(e, "__context__", None)
    return EXIT_SIGTERM if isinstance(cause, Terminated) else EXIT_SIGINT


def caused_by_interrupt(e: BaseException) -> bool:
    """Whether ``e`` is, or was raised while handling, a Ctrl-C or SIGTERM: a signal that lands
    inside a C extension's module initialisation (mujoco's, pinocchio's) surfaces as
    ``ImportError: initialization failed`` caused by the KeyboardInterrupt."""
    seen: set[int] = set()
    cur: BaseException | None = e
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return True
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return False


def install_handlers() -> None:
    """SIGTERM -> ``Terminated``, SIGINT -> KeyboardInterrupt, unless someone set their own."""
    for sig, handler in ((signal.SIGTERM, terminate), (signal.SIGINT, interrupt)):
        if signal.getsignal(sig) in (signal.SIG_DFL, signal.default_int_handler):
            signal.signal(sig, handler)
