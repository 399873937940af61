"""Pictures of run logs (placeholder until kinteach.record lands)."""

from __future__ import annotations


def plot_run(runlog, out, *, force: bool = False) -> None:  # noqa: ANN001
    raise NotImplementedError
