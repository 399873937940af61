"""The guiding hand's force law: a clipped, faded spring-damper on a robot point.

    f(t) = fade(t) clip_norm(s (K (x_d - x) - D xdot), s F_max)

with x, xdot the frame origin's world position and velocity (m, m/s), x_d the ``target`` (or the
frame's reference position plus ``offset``), K the stiffness (N/m), D the damping (N s/m), F_max
the bound (N). ``fade`` is a raised-cosine ramp in over ``ramp`` s after ``start`` and out over
``ramp`` s before ``stop``: 0.5 (1 - cos(pi tau / ramp)).

**Escalation** ([Saveriano2015] II: "the user perceives that the robot is not accomplishing its
guidance, then he simply increases the applied force"): with ``escalate = r`` N/s, a firmness
E (N) grows by r dt each step in which the hand is active and ||x_d - x|| > ``escalate_above``;
it never decreases. The whole hand stiffens with it, s = 1 + E / F_max, so both the spring force
and its bound grow (a firmer arm, not a different target), until s F_max reaches
``escalate_max``. Once the robot follows, the error and thus the spring force fall by themselves.
"""

from __future__ import annotations

import math


def fade(t: float, start: float, stop: float | None, ramp: float) -> float:
    """Raised-cosine window in [0, 1]: 0 outside [start, stop), 1 away from the edges."""
    if t < start or (stop is not None and t >= stop):
        return 0.0
    if ramp <= 0.0:
        return 1.0
    tau = min(t - start, math.inf if stop is None else stop - t)
    if tau >= ramp:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * tau / ramp))


def clip_norm(f: tuple[float, float, float], bound: float) -> tuple[float, float, float]:
    """f scaled down to norm ``bound`` if it is longer (direction kept)."""
    n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    if n <= bound or n == 0.0:
        return f
    k = bound / n
    return (f[0] * k, f[1] * k, f[2] * k)


def spring_force(
    x_d: tuple[float, float, float],
    x: tuple[float, float, float],
    xdot: tuple[float, float, float],
    K: float,
    D: float,
    bound: float,
    scale: float = 1.0,
) -> tuple[float, float, float]:
    """clip_norm(s (K (x_d - x) - D xdot), s bound), N (all vectors world frame)."""
    f = (
        scale * (K * (x_d[0] - x[0]) - D * xdot[0]),
        scale * (K * (x_d[1] - x[1]) - D * xdot[1]),
        scale * (K * (x_d[2] - x[2]) - D * xdot[2]),
    )
    return clip_norm(f, scale * bound)
