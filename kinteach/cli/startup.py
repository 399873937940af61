"""A command's set-up without the cyclic garbage collector, in the console script's process.

Setting up a run imports mujoco, pinocchio, numpy and most of kinteach and builds the robot, the
references and the controller: some 10^5 objects, nearly none of them garbage in a cycle, and
nearly all of them alive until the process exits. Collecting while they come is wasted work: the
collector's passes over them (one full pass among them) are a large part of a short run's
start-up (docs/DEVELOPING.md, start-up, has the measurement). So ``setting_up`` pauses the
collector; on leaving, it freezes what is alive (``gc.freeze``: moved where the collector never
looks again, which for set-up state that lives as long as the process changes nothing) and
resumes collecting, for what the run itself allocates.

This is a decision about a whole process, so only the console script (``kinteach.cli.entry``)
makes it, by calling ``own_process``. Anywhere else (tests calling the CLI in their own process,
a program calling ``run_cli``), ``setting_up`` leaves the collector alone.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

_OWN_PROCESS = False  # True once the console script has said the process is its own


def own_process() -> None:
    """Let ``setting_up`` pause and freeze: called by the console script's entry only."""
    global _OWN_PROCESS
    _OWN_PROCESS = True


@contextmanager
def setting_up() -> Iterator[None]:
    """Inside: the collector paused (if the process is the console script's and it was on).
    On leaving, even by an exception: what is alive frozen, the collector on again."""
    if not (_OWN_PROCESS and gc.isenabled()):
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.enable()
