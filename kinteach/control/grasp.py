"""Grasp and release positions set by touch ([Saveriano2015] V-A), and the adapted reference.

"If the grasping position is not set yet, the robot waits until its end-effector is touched.
Then, the current position is saved as grasping position and the motion primitive executed. A
similar approach is used for the release position." :class:`TouchReference` is the reference
of the primitive's frame under that rule, one step at a time.

Phases (``mode`` = ``"none"``, ``"start"``, ``"goal"`` or ``"both"``):

``wait_start`` (modes start, both)
    The robot holds still at its start. While it is touched (the transition rule's index > 0;
    the controller then gives ``T_ic`` the first priority, ``[T_ic, T_ee]``) the hold point
    follows the frame, so ``T_ee`` keeps only the orientation and the teacher moves the frame
    freely. The touch has ended when no touch was seen for ``hold_s`` seconds after one of at
    least ``min_touch_s``; the frame's position when the touch stopped is stored as the start
    ``p_s`` and the primitive starts ``hold_s`` later (primitive time ``tau = t - t_0``).
``run``
    The primitive with its start moved to ``p_s``, blended out toward the learned goal
    ``p(T)`` (and, with a stored goal ``p_g``, blended into it):

        p'(tau) = p(tau) + (1 - b(tau)) (p_s - p(0)) + b(tau) (p_g - p(T))          (m)
        v'(tau) = v(tau) + b'(tau) ((p_g - p(T)) - (p_s - p(0)))                    (m/s)

    with the quintic ``b(tau) = 10 u^3 - 15 u^4 + 6 u^5``, ``u = tau / T`` (C2, b(0) = 0,
    b(T) = 1, zero slope and curvature at both ends). Without a stored start ``p_s = p(0)``;
    without a stored goal ``p_g = p(T)``. After ``tau = T`` it holds ``p'(T) = p_g``.
``wait_goal`` (modes goal, both)
    At ``tau = T`` the frame holds the goal and waits for a touch as in ``wait_start``; the
    position where that touch ends is stored as the release position ``p_g`` (this run's
    reference then holds it; a later run takes it as ``goal_position``).
``done``
    Holds ``p_g``.

The adaptation is smooth: at ``tau = 0`` the reference equals ``p_s``, where the frame rests.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from kinteach.errors import InputError

TOUCH_MODES = ("none", "start", "goal", "both")
HOLD_S = 0.3  # s without touch that ends a touch (longer than the rule's 50 ms dwell)
MIN_TOUCH_S = 0.05  # s of touch that counts (shorter blips are ignored)


def quintic_blend(u: float) -> tuple[float, float]:
    """``(b(u), db/du)`` of ``b = 10 u^3 - 15 u^4 + 6 u^5`` on [0, 1] (clamped outside)."""
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    u2 = u * u
    return u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - u) * (1.0 - u)


class TouchReference:
    """The primitive frame's reference with start/goal set by touch (see the module docstring).

    Args:
        P: (K+1, 3) reference positions [m] on the control grid (``CartesianReference.table[0]``).
        V: (K+1, 3) reference velocities [m/s] on the same grid.
        dt: grid period [s].
        mode: one of ``TOUCH_MODES``.
        goal_position: (3,) a release position already known [m] (e.g. stored by a previous
            run), or None.
        hold_s: time without touch that ends a touch [s].
    """

    def __init__(
        self,
        P: np.ndarray,
        V: np.ndarray,
        dt: float,
        mode: str = "none",
        *,
        goal_position: Sequence[float] | None = None,
        hold_s: float = HOLD_S,
    ) -> None:
        if mode not in TOUCH_MODES:
            raise InputError(f"wait_for_touch = {mode!r}: must be one of {', '.join(TOUCH_MODES)}")
        self._P = P.tolist()
        self._V = V.tolist()
        self._kend = len(self._P) - 1
        self.dt = float(dt)
        self.T = self._kend * self.dt  # s, primitive duration on the grid
        self.mode = mode
        self.hold_s = float(hold_s)
        p0, pT = self._P[0], self._P[-1]
        self._d_s = (0.0, 0.0, 0.0)  # start offset p_s - p(0)
        self._d_g = (0.0, 0.0, 0.0)  # goal offset p_g - p(T)
        if goal_position is not None:
            g = [float(v) for v in goal_position]
            self._d_g = (g[0] - pT[0], g[1] - pT[1], g[2] - pT[2])
        self.start: list[float] | None = None  # stored p_s
        self.goal: list[float] | None = list(goal_position) if goal_position is not None else None
        self.t_start: float | None = None  # when p_s was stored, s
        self.t_goal: float | None = None
        self.t0 = 0.0  # sim time of tau = 0, s
        self.phase = "wait_start" if mode in ("start", "both") else "run"
        self._plain = not self.adapted  # offsets stay 0: _run returns the table's rows as they are
        self._hold = list(p0)
        self._touched_s = 0.0
        self._free_s = 0.0

    @property
    def adapted(self) -> bool:
        """Whether the reference differs from the primitive's (a touch mode or a stored goal)."""
        return self.mode != "none" or self.goal is not None

    @property
    def waiting(self) -> bool:
        """In a waiting phase (touch gives ``T_ic`` the first priority)."""
        return self.phase in ("wait_start", "wait_goal")

    def _wait(self, t: float, p: Sequence[float], touched: bool) -> bool:
        """One waiting step; True when a touch has just ended (the hold point is stored)."""
        if touched:
            self._hold = [p[0], p[1], p[2]]
            self._touched_s += self.dt
            self._free_s = 0.0
            return False
        if self._touched_s < MIN_TOUCH_S:
            self._touched_s = 0.0
            return False
        self._free_s += self.dt
        return self._free_s >= self.hold_s - 1e-12

    def step(
        self, t: float, p: Sequence[float], touched: bool
    ) -> tuple[list[float], tuple[float, float, float]]:
        """Reference ``(p_ref [m], v_ref [m/s])`` at sim time ``t`` [s] given the frame's
        position ``p`` [m] and whether it is touched now."""
        zero = (0.0, 0.0, 0.0)
        if self.phase == "wait_start":
            if not self._wait(t, p, touched):
                return self._hold, zero
            self.start = list(self._hold)
            p0 = self._P[0]
            self._d_s = (self.start[0] - p0[0], self.start[1] - p0[1], self.start[2] - p0[2])
            self.t_start = t - self.hold_s
            self.t0 = t
            self.phase = "run"
        if self.phase == "run":
            tau = t - self.t0
            if tau < self.T or self.mode in ("none", "start"):
                return self._run(tau)
            self.phase = "wait_goal"
            self._hold, _ = self._run(self.T)
            self._touched_s = self._free_s = 0.0
        if self.phase == "wait_goal":
            if not self._wait(t, p, touched):
                return self._hold, zero
            self.goal = list(self._hold)
            self.t_goal = t - self.hold_s
            self.phase = "done"
        return self.goal, zero  # type: ignore[return-value]

    def _run(self, tau: float) -> tuple[list[float], tuple[float, float, float]]:
        k = int(tau / self.dt + 0.5)
        k = 0 if k < 0 else (k if k < self._kend else self._kend)
        P, V = self._P[k], self._V[k]
        if self._plain:  # no touch mode, no stored goal: the primitive's own reference
            return P, (V if k < self._kend else (0.0, 0.0, 0.0))
        ds, dg = self._d_s, self._d_g
        b, db = quintic_blend(k * self.dt / self.T) if self.T > 0.0 else (1.0, 0.0)
        a = 1.0 - b
        r = db / self.T if self.T > 0.0 else 0.0  # db/dtau, 1/s
        p = [P[i] + a * ds[i] + b * dg[i] for i in range(3)]
        v = (
            V[0] + r * (dg[0] - ds[0]) if k < self._kend else 0.0,
            V[1] + r * (dg[1] - ds[1]) if k < self._kend else 0.0,
            V[2] + r * (dg[2] - ds[2]) if k < self._kend else 0.0,
        )
        return p, v

    def primitive_time(self, t: float) -> float:
        """Primitive time ``tau = t - t_0`` [s] (clamped at 0 while waiting to start)."""
        return max(0.0, t - self.t0) if self.phase != "wait_start" else 0.0

    def as_dict(self) -> dict:
        """Summary entry: mode, stored start/goal positions [m] and times [s]."""
        r = lambda v: None if v is None else [round(float(x), 7) for x in v]  # noqa: E731
        return {
            "mode": self.mode,
            "phase": self.phase,
            "start": r(self.start),
            "t_start": None if self.t_start is None else round(self.t_start, 6),
            "primitive_t0": round(self.t0, 6),
            "goal": r(self.goal),
            "t_goal": None if self.t_goal is None else round(self.t_goal, 6),
        }
