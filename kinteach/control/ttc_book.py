"""TTC's bookkeeping over a run: transitions, time per definition, touch-adapted errors, trace.

What ``TTCController.summary`` reports under ``ttc`` and ``frames`` (docs/design.md 3.6) and the
per-step trace tests read (``TTCOptions.record``). Nothing here feeds back into the law.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(slots=True)
class FrameError:
    """Running error of a frame against the reference actually commanded (touch-adapted)."""

    n: int = 0
    sum_sq: float = 0.0  # m^2
    max_sq: float = 0.0  # m^2
    final: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the last position, m

    def add(self, p: Sequence[float], r: Sequence[float]) -> None:
        """One step: the frame's position ``p`` and its reference ``r`` (3 floats each, m)."""
        e2 = (p[0] - r[0]) ** 2 + (p[1] - r[1]) ** 2 + (p[2] - r[2]) ** 2
        self.n += 1
        self.sum_sq += e2
        if e2 > self.max_sq:
            self.max_sq = e2
        self.final = (p[0], p[1], p[2])

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``frames`` entry: max and RMS error, final position (0.1 um)."""
        return {
            "error_max_m": round(math.sqrt(self.max_sq), 7),
            "error_rms_m": round(math.sqrt(self.sum_sq / self.n), 7) if self.n else 0.0,
            "final": [round(v, 7) for v in self.final],
        }


class TTCBook:
    """The records of one run (made anew at each ``reset``).

    Args:
        names: the definitions' names (``"[T_ee, T_ic]"``), in index order.
        frames: the frames whose touch-adapted error is kept (EE, and the null-space frame).
    """

    def __init__(self, names: Sequence[str], frames: Sequence[str]) -> None:
        self.names = list(names)
        self.transitions: list[dict[str, Any]] = []
        self.steps_in = [0] * len(self.names)  # control steps with each definition the target
        self.errors = {frame: FrameError() for frame in frames}
        self.trace: dict[str, list] = {"t": [], "w": [], "qdot_norm": [], "bound": [], "qdot": []}

    def transition(self, t: float, old: int, new: int, force_n: float) -> None:
        """The rule's target changed from definition ``old`` to ``new`` at ``t`` [s] under the
        filtered force ``force_n`` [N]."""
        self.transitions.append(
            {"t": round(t, 6), "from": self.names[old], "to": self.names[new],
             "force_n": round(force_n, 4)}
        )  # fmt: skip

    def record(self, t: float, w: np.ndarray, qdot: np.ndarray, bound: float) -> None:
        """One step of the trace: weights (l,), ``||qdot||`` and Theorem 1's bound, rad/s."""
        tr = self.trace
        tr["t"].append(t)
        tr["w"].append(np.array(w))
        tr["qdot_norm"].append(float(np.linalg.norm(qdot)))
        tr["bound"].append(bound)
        tr["qdot"].append(qdot.copy())

    def time_in_definition(self, dt: float) -> dict[str, float]:
        """s with each definition the target, by name."""
        return {n: round(c * dt, 6) for n, c in zip(self.names, self.steps_in, strict=True)}

    def frame_errors(self) -> dict[str, dict[str, Any]]:
        """The summary's ``frames``: each kept frame's error entry."""
        return {name: e.as_dict() for name, e in self.errors.items()}
