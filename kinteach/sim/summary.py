"""What a run leaves behind: its statistics, the summary (docs/design.md §3.6), the result.

The loop fills a ``RunStats`` step by step (tracking errors every step, interaction windows at
every teacher step, clearance, warnings and the taught motion at every logged sample);
``run_result`` turns it into the ``RunResult`` ``simulate`` returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from kinteach.sim.alerts import RunAlerts
from kinteach.sim.clearance import ClearanceMonitor
from kinteach.sim.config import RunResult
from kinteach.sim.setup import RunSetup
from kinteach.sim.stats import InteractionWindows, TrackingError


@dataclass(slots=True)
class Taught:
    """The primitive frame's motion at the log rate (``RunResult.taught``'s columns)."""

    t: list[float] = field(default_factory=list)  # s
    positions: list[tuple[float, float, float]] = field(default_factory=list)  # m, world
    interaction: list[int] = field(default_factory=list)  # 1: an applied force above f_i


@dataclass(slots=True)
class RunStats:
    """The statistics one run accumulates (mutable; the loop's to fill)."""

    errors: dict[str, TrackingError]  # driven frame -> its tracking error
    windows: InteractionWindows
    clearance: ClearanceMonitor
    alerts: RunAlerts
    taught: Taught = field(default_factory=Taught)


def run_summary(setup: RunSetup, stats: RunStats, status: str, steps: int, wall: float) -> dict:
    """The run summary (docs/design.md §3.6) after ``steps`` steps in ``wall`` seconds."""
    sim_t = steps * setup.config.dt
    ctrl = setup.controller
    return {
        "status": status,
        "duration_s": round(sim_t, 9),
        "steps": steps,
        "realtime_factor": round(sim_t / wall, 2) if wall > 0 else math.inf,
        "controller": setup.config.controller,
        "robot": str(setup.robot.name),
        "frames": {name: e.as_dict() for name, e in stats.errors.items()},
        "interaction": stats.windows.finish(),
        "obstacles": {n: c.as_dict() for n, c in stats.clearance.result().items()},
        # a controller's own summary (TTC: definitions, transitions, time per definition;
        # tube: per-frame deviation, radius and share of time inside the tube)
        **(ctrl.summary() if hasattr(ctrl, "summary") else {}),
        **({"warnings": stats.alerts.as_list()} if stats.alerts.items else {}),
    }


def run_result(
    setup: RunSetup, stats: RunStats, status: str, cause: str | None, steps: int, wall: float
) -> RunResult:
    """The ``RunResult`` of a run that ended with ``status`` (``cause``: why, if not ok)."""
    primary = setup.driven[0]
    taught = stats.taught
    return RunResult(
        status=status,
        summary=run_summary(setup, stats, status, steps, wall),
        steps=steps,
        wall_s=wall,
        cause=cause,
        taught={
            "t": taught.t,
            "columns": tuple(primary.primitive.dims),
            "positions": taught.positions,
            "interaction": taught.interaction,
            "frame": primary.name,
        },
    )
