"""The error hierarchy. The CLI maps each kind to its exit code (docs/design.md 3.1).

- ``InputError`` (exit 2): bad usage or bad input: a missing, malformed or inconsistent file, an
  out-of-range value. The message names the file (when there is one) and the problem, in one line.
- ``DivergenceError`` (exit 3): the simulation diverged or became unstable.
- ``GateError`` (exit 4): a ``--fail-if`` gate was not met.
Anything else is a bug (exit 1) and keeps its traceback.
"""

from __future__ import annotations


class KinteachError(Exception):
    """Root of kinteach's own errors."""

    exit_code = 1


class InputError(KinteachError):
    """Bad input: a file or value the user gave is missing, malformed or out of range."""

    exit_code = 2

    def __init__(self, message: str, *, path: object | None = None) -> None:
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path else message)


class DivergenceError(KinteachError):
    """The simulation diverged (NaN, runaway velocity, joint-limit blow-through)."""

    exit_code = 3
    #: the run's result up to the divergence (``kinteach.sim.loop``; its summary for ``--json``)
    result: object = None


class GateError(KinteachError):
    """A ``--fail-if`` gate was not met."""

    exit_code = 4
