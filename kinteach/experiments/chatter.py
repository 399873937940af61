"""Chatter of TTC's priorities in a taught run: how often the rule switched and how often the
barycentric weights swung back and forth (issue 14 item 5).

A teacher holding near a threshold must cause at most a few transitions
(:mod:`kinteach.control.transition`: filter, hysteresis, dwell, release time, priority latch).
Two measures per run, both from the run's files:

- **transitions**: the rule's changes of the target definition (``summary["ttc"]
  ["transitions"]``);
- **weight reversals**: the number of times the weight of the teacher-first definition
  ``[T_ic, T_ee]`` turns from rising to falling or back by at least :data:`SWING` (a
  hysteretic count of its extrema, read from the run log's ``/ttc`` series): what a person
  feels as the arm alternating between yielding and stiff.

The control of the claim is the same taught run with the anti-chatter design switched off
(:data:`RULE_OFF`: the rule as it was before issue 14).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

SWING = 0.1
"""A weight reversal counts when the weight moves back by at least this much (of 1)."""
MAX_TRANSITIONS = 6
"""At most this many rule transitions per taught run (a few: a push in, a hold, a release)."""
MAX_REVERSALS = 4
"""At most this many reversals of the teacher-first weight per taught run."""
RULE_OFF: Mapping[str, Any] = {
    "hysteresis": 0.0,
    "force_filter": 0.0,
    "dwell": 0.0,
    "release": 0.0,
    "latch": False,
}
"""TTC options that switch the whole anti-chatter design off (Table I on the raw estimate)."""
RULE_OFF_TEXT = "anti-chatter off (no filter, hysteresis, dwell, release time or latch)"
T3 = "[T_ic, T_ee"  # the teacher-first definition's name starts so (with or without T_ns)


@dataclass(frozen=True, slots=True)
class Switching:
    """A run's switching: its transitions and the reversals of the teacher-first weight."""

    transitions: int
    reversals: int

    @property
    def score(self) -> float:
        """The larger of the two, each as a share of its bound (> 1: chatter)."""
        return max(self.transitions / MAX_TRANSITIONS, self.reversals / MAX_REVERSALS)


def reversals(w: np.ndarray, swing: float = SWING) -> int:
    """Number of direction reversals of ``w`` (T,) by at least ``swing`` (hysteretic)."""
    if w.size < 2:
        return 0
    w0 = float(w[0])
    n, direction, extreme = 0, 0, w0
    for x in map(float, w[1:]):
        if direction == 0:  # not yet moved by a swing from the start
            if abs(x - w0) >= swing:
                direction, extreme = (1 if x > w0 else -1), x
        elif direction > 0:
            if x > extreme:
                extreme = x
            elif x < extreme - swing:
                n, direction, extreme = n + 1, -1, x
        else:
            if x < extreme:
                extreme = x
            elif x > extreme + swing:
                n, direction, extreme = n + 1, 1, x
    return n


def switching(summary: Mapping[str, Any], series: Any) -> Switching:
    """The switching of one TTC run from its summary and its ``RunSeries``."""
    ttc = summary.get("ttc") or {}
    names: Sequence[str] = ttc.get("definitions", [])
    k = next((i for i, n in enumerate(names) if n.startswith(T3)), None)
    w = series.ttc_w
    rev = reversals(w[:, k]) if k is not None and w.ndim == 2 and w.shape[0] else 0
    return Switching(len(ttc.get("transitions", [])), rev)


def statement(runs: str) -> str:
    """The claim's statement for ``runs`` (``"the three taught runs"``)."""
    return (
        f"no chatter in {runs}: the larger of transitions / {MAX_TRANSITIONS} and reversals of "
        f"the [T_ic, T_ee] weight (by >= {SWING:g}) / {MAX_REVERSALS}, worst run"
    )
