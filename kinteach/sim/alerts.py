"""Run warnings for the summary's ``warnings[]`` (docs/design.md 3.7): ``{kind, t, message}``.

Checked at every logged sample (``--log-rate``, 100 Hz by default):

- ``tracking``: the primitive frame is farther than ``TRACKING_BOUND_M`` from its reference
  while no teacher force acts (a taught deviation is the point of teaching, not a fault);
- ``phantom_contact``: the estimated external force exceeds f_i while no force is applied:
  model error (unmodelled friction, inertia, a stiff contact of the robot with itself) read as
  a touch.

"No teacher force" means none above ``APPLIED_ZERO_N`` now nor during the last ``RELEASE_S``.

A warning is issued when its condition starts, again each time it starts anew, at most
``MAX_PER_KIND`` times per kind (the summary stays short on a run that is wrong throughout).
"""

from __future__ import annotations

from dataclasses import dataclass, field

TRACKING_BOUND_M = 0.01
"""Tracking error that warrants a warning [m]: 10 mm, three times the 3 mm every controller
keeps on a reachable primitive without a teacher (the impedance baseline's lag included)."""
APPLIED_ZERO_N = 0.5  # an applied force below this [N] counts as none
RELEASE_S = 1.0
"""Time after the last applied force [s] before either check applies again: the momentum
observer's estimate decays and the controller brings the frame back within this."""
MAX_PER_KIND = 5


@dataclass(slots=True)
class RunAlerts:
    """Collects the warnings of one run (see the module docstring)."""

    f_i: float
    bound_m: float = TRACKING_BOUND_M
    items: list[dict] = field(default_factory=list)
    _on: dict[str, bool] = field(default_factory=dict)
    _count: dict[str, int] = field(default_factory=dict)
    _last_touch: float = -float("inf")

    def sample(
        self, t: float, frame: str, error_m: float, f_est_n: float, f_applied_n: float
    ) -> None:
        """One logged sample at sim time t [s]: the frame's tracking error [m], the estimated
        external force norm [N] and the largest applied force norm [N]."""
        if f_applied_n >= APPLIED_ZERO_N:
            self._last_touch = t
        free = t - self._last_touch > RELEASE_S  # no teacher now nor just before
        if self._check("tracking", error_m > self.bound_m and free):
            self._add(
                "tracking", t,
                f"frame {frame} is {1e3 * error_m:.1f} mm from its reference (bound "
                f"{1e3 * self.bound_m:.0f} mm) with no teacher force",
            )  # fmt: skip
        if self._check("phantom_contact", f_est_n > self.f_i and free):
            self._add(
                "phantom_contact", t,
                f"estimated external force {f_est_n:.1f} N (above f_i = {self.f_i:g} N) with no "
                "applied force: model error read as contact",
            )  # fmt: skip

    def _check(self, kind: str, cond: bool) -> bool:
        """Whether ``cond`` has just turned true (a new warning of ``kind``; the message is
        formatted only then)."""
        rising = cond and not self._on.get(kind, False)
        self._on[kind] = cond
        return rising

    def _add(self, kind: str, t: float, message: str) -> None:
        n = self._count.get(kind, 0)
        if n < MAX_PER_KIND:
            self.items.append({"kind": kind, "t": round(t, 6), "message": message})
        self._count[kind] = n + 1

    def as_list(self) -> list[dict]:
        """The warnings in time order."""
        return sorted(self.items, key=lambda w: (w["t"], w["kind"]))
