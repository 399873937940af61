"""Divergence detection: stop a run whose state is no longer physical.

A run has diverged when (checked in this order):
- the state holds NaN or inf, or MuJoCo reported a bad acceleration (it then silently resets the
  state to ``qpos0``, so its warning counter is watched too);
- a joint runs away: ``|qd_j| > VELOCITY_FACTOR * v_max_j`` (3x the joint's velocity limit);
- a joint blows through a limit: ``q_j`` beyond ``[q_min_j, q_max_j]`` by more than
  ``LIMIT_MARGIN_RAD`` (MuJoCo's URDF limits are soft constraints, so a small excursion is normal).

The check is a handful of vectorized numpy calls, so the loop runs it every few steps
(``CHECK_EVERY``): NaN and runaway velocities persist, so they are still caught within 10 ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

VELOCITY_FACTOR = 3.0
LIMIT_MARGIN_RAD = 0.1  # about 6 deg past a limit: far beyond what the soft limit lets through
CHECK_EVERY = 10  # steps


@dataclass(frozen=True, slots=True)
class Divergence:
    """Why a run stopped: the sim time [s] and a one-line cause."""

    t: float
    cause: str


class DivergenceMonitor:
    """Checks q, qd against the robot's limits.

    Args:
        joint_names: (nq,) names, Pinocchio order.
        q_min, q_max: (nq,) joint limits [rad].
        v_max: (nq,) velocity limits [rad/s].
    """

    def __init__(
        self,
        joint_names: tuple[str, ...],
        q_min: np.ndarray,
        q_max: np.ndarray,
        v_max: np.ndarray,
    ) -> None:
        self.names = tuple(joint_names)
        self.lo = np.asarray(q_min, float) - LIMIT_MARGIN_RAD  # (nq,)
        self.hi = np.asarray(q_max, float) + LIMIT_MARGIN_RAD  # (nq,)
        vmax = np.asarray(v_max, float)
        self.vlim = np.where(np.isfinite(vmax) & (vmax > 0), VELOCITY_FACTOR * vmax, np.inf)
        self.warnings_seen = 0

    def check(
        self, t: float, q: np.ndarray, qd: np.ndarray, bad_qacc: int = 0
    ) -> Divergence | None:
        """None if the state is sane, else the first cause found."""
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            return Divergence(t, f"non-finite state at t = {t:.3f} s")
        if bad_qacc > self.warnings_seen:
            self.warnings_seen = bad_qacc
            return Divergence(
                t, f"MuJoCo reported a bad (non-finite or huge) acceleration at t = {t:.3f} s"
            )
        over = np.abs(qd) - self.vlim
        j = int(np.argmax(over))
        if over[j] > 0:
            return Divergence(
                t,
                f"runaway velocity at t = {t:.3f} s: {self.names[j]} at {qd[j]:.3g} rad/s "
                f"(> {VELOCITY_FACTOR:g} x its {self.vlim[j] / VELOCITY_FACTOR:.3g} rad/s limit)",
            )
        below = self.lo - q
        above = q - self.hi
        j = int(np.argmax(np.maximum(below, above)))
        if below[j] > 0 or above[j] > 0:
            lim = self.lo[j] + LIMIT_MARGIN_RAD if below[j] > 0 else self.hi[j] - LIMIT_MARGIN_RAD
            return Divergence(
                t,
                f"joint-limit blow-through at t = {t:.3f} s: {self.names[j]} at {q[j]:.3f} rad "
                f"(limit {lim:.3f} rad)",
            )
        return None
