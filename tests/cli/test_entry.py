"""The exit code of an interrupt that surfaces as another exception."""

from __future__ import annotations

import pytest

from kinteach.cli.entry import Terminated, caused_by_interrupt


def _import_failure(cause: BaseException | None) -> ImportError:
    """What pybind11 raises when a signal lands inside a module's initialisation."""
    try:
        try:
            if cause is not None:
                raise cause
            raise ValueError("no interrupt")
        except BaseException as inner:
            raise ImportError("initialization failed") from inner
    except ImportError as e:
        return e


@pytest.mark.parametrize("cause", [KeyboardInterrupt(), Terminated("signal 15")])
def test_an_import_failed_by_a_signal_is_an_interrupt(cause: BaseException) -> None:
    assert caused_by_interrupt(_import_failure(cause))


def test_an_import_failed_otherwise_is_a_bug() -> None:
    assert not caused_by_interrupt(_import_failure(None))
    assert not caused_by_interrupt(RuntimeError("plain"))
