"""Run statistics for the summary (docs/design.md §3.6): tracking errors and interaction windows.

- ``frames.<name>.error_max_m`` / ``error_rms_m``: the Euclidean distance between the frame's
  position and the reference its primitive commands at the same sim time, every step.
- ``interaction``: the windows during which a frame was "interacting": the norm of the **applied**
  (ground-truth) teacher force at that frame exceeds ``f_i`` (5 N by default, the TTC threshold of
  [Saveriano2015] Table I). The applied force, not the estimate, defines what the teacher taught;
  the estimate is logged beside it. ``refine`` uses these windows as the correction window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

F_INTERACTION_N = 5.0


@dataclass(slots=True)
class TrackingError:
    """Streaming max and RMS of a frame's position error [m]."""

    n: int = 0
    sum_sq: float = 0.0
    max: float = 0.0
    final: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def add(self, p0: float, p1: float, p2: float, r0: float, r1: float, r2: float) -> None:
        """One sample: actual (p) and reference (r) positions [m]."""
        e2 = (p0 - r0) ** 2 + (p1 - r1) ** 2 + (p2 - r2) ** 2
        self.n += 1
        self.sum_sq += e2
        if e2 > self.max:
            self.max = e2
        self.final = (p0, p1, p2)

    def set_sums(
        self, n: float, sum_sq: float, max_sq: float, p0: float, p1: float, p2: float
    ) -> None:
        """Take the sums ``add`` would have made (``kinteach.native.track_error``'s acc)."""
        self.n, self.sum_sq, self.max, self.final = int(n), sum_sq, max_sq, (p0, p1, p2)

    def as_dict(self) -> dict:
        """Summary entry (rounded to 0.1 um so the JSON stays readable)."""
        return {
            "error_max_m": _r(math.sqrt(self.max)),
            "error_rms_m": _r(math.sqrt(self.sum_sq / self.n) if self.n else 0.0),
            "final": [_r(v) for v in self.final],
        }


@dataclass(slots=True)
class InteractionWindows:
    """Contiguous windows of ``|f| > f_i`` per frame, with the peak force in each."""

    f_i: float = F_INTERACTION_N
    windows: list[dict] = field(default_factory=list)
    _open: dict[str, list[float]] = field(default_factory=dict)  # frame -> [start, last, fmax]

    def add(self, t: float, frame: str, f_norm: float) -> bool:
        """One sample at sim time t [s]; returns whether the frame is interacting."""
        active = f_norm > self.f_i
        w = self._open.get(frame)
        if active:
            if w is None:
                self._open[frame] = [t, t, f_norm]
            else:
                w[1] = t
                if f_norm > w[2]:
                    w[2] = f_norm
        elif w is not None:
            self._close(frame)
        return active

    def _close(self, frame: str) -> None:
        start, stop, fmax = self._open.pop(frame)
        self.windows.append(
            {"frame": frame, "start": _r(start, 6), "stop": _r(stop, 6), "force_max_n": _r(fmax, 4)}
        )

    def finish(self) -> list[dict]:
        """Close open windows; windows sorted by start time, then frame."""
        for frame in sorted(self._open):
            self._close(frame)
        return sorted(self.windows, key=lambda w: (w["start"], w["frame"]))


def _r(x: float, digits: int = 7) -> float:
    return float(round(x, digits))
