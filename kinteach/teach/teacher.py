"""The scripted teacher: the forces a teach script applies, one control step at a time."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from kinteach.teach.guide import fade, spring_force
from kinteach.teach.profile import LowPassFilter
from kinteach.teach.script import GuideSpec, TeachScript

FORCE_EPS = 1e-6  # N, forces below this are not reported (a filter's decaying tail)
DT_REL_TOL = 1e-6  # relative tolerance on the spacing of successive calls


@dataclass(frozen=True, slots=True)
class AppliedForce:
    """A force to apply this step.

    Attributes:
        frame: the frame it acts on.
        point_offset: (3,) application point in that frame, m.
        force: (3,) world frame, N.
        label: which script entry produced it ("force[0]", "guide[1]").
    """

    frame: str
    point_offset: np.ndarray
    force: np.ndarray
    label: str = ""


def _frozen(v: Sequence[float]) -> np.ndarray:
    """A read-only float array (3,) (shared between steps, so nobody may write into it)."""
    a = np.array(v, dtype=float)
    a.flags.writeable = False
    return a


_ZERO3 = _frozen((0.0, 0.0, 0.0))


def _floats3(v: Sequence[float]) -> tuple[float, float, float]:
    """The first three entries of a (3,) array or sequence as Python floats (one ``tolist``
    for an array: indexing it three times costs ~3x more)."""
    if isinstance(v, np.ndarray):
        a, b, c = v.tolist()[:3]
        return (float(a), float(b), float(c))
    return (float(v[0]), float(v[1]), float(v[2]))


PointState = tuple[Sequence[float], Sequence[float], Sequence[float] | None]


class Teacher:
    """Steps a teach script at a fixed dt.

    Call ``forces(t, points)`` exactly once per control step, with t advancing by ``dt`` (the
    filters and the escalation integrate per call; a different spacing raises ValueError).
    ``points`` maps each guided frame to (pos (3,), vel (3,), ref_pos (3,) or None), world frame,
    m and m/s; it is needed only for frames with an active guide (ref_pos only for guides with
    an ``offset``).
    """

    def __init__(self, script: TeachScript, dt: float) -> None:
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive number of seconds, got {dt}")
        self.script = script
        self.dt = float(dt)
        self._filters = [
            None if f.filter is None else LowPassFilter(f.filter, self.dt) for f in script.forces
        ]
        self._firmness = [0.0] * len(script.guides)  # E, N (escalation)
        self._last_t: float | None = None
        # per-force constants, and the last AppliedForce with its magnitude: a force whose
        # magnitude did not change (a held step, a settled filter) is handed out again, the
        # same object (its arrays are read-only), so the loop and the applier skip the work
        self._consts = [
            (
                spec.frame,
                tuple(float(u) for u in spec.direction),
                _frozen(spec.point),
                f"force[{i}]",
            )
            for i, spec in enumerate(script.forces)
        ]
        self._last: list[tuple[float, AppliedForce] | None] = [None] * len(script.forces)
        self._out: list[AppliedForce] = []  # the last call's list: handed out again when every
        # force in it is held and no guide acts (the loop then sees the same list object)
        self._guide_labels = [f"guide[{i}]" for i in range(len(script.guides))]
        self._dt_tol = DT_REL_TOL * self.dt + 1e-12

    def forces(
        self, t: float, points: Mapping[str, PointState] | None = None
    ) -> list[AppliedForce]:
        """The forces at time t (s), advancing the teacher's state by one dt.

        The arrays of the returned forces are read-only (an unchanged force is the same object
        as at the previous call), and when no force changed the list itself is the previous
        call's: treat it as read-only too."""
        last_t = self._last_t
        if last_t is not None and abs(t - last_t - self.dt) > self._dt_tol:
            raise ValueError(
                f"Teacher.forces called at t={t} after t={last_t}; calls must be dt={self.dt} apart"
            )
        self._last_t = t
        out: list[AppliedForce] = []
        script = self.script
        held = True  # every force of this step is the previous step's object, in its place
        prev = self._out
        for i, spec in enumerate(script.forces):
            u = spec.profile.magnitude(t)
            flt = self._filters[i]
            if flt is None:
                m = u
            else:
                m = flt.output()
                flt.step(u)
            if abs(m) >= FORCE_EPS:
                last = self._last[i]
                if last is not None and last[0] == m:
                    held = held and len(out) < len(prev) and prev[len(out)] is last[1]
                    out.append(last[1])
                    continue
                frame, (u0, u1, u2), point, label = self._consts[i]
                a = AppliedForce(frame, point, _frozen((m * u0, m * u1, m * u2)), label)
                self._last[i] = (m, a)
                out.append(a)
                held = False
        if not script.guides:
            if held and len(out) == len(prev):
                return prev  # the same list: nothing changed
            self._out = out
            return out
        pts = points or {}
        for i, g in enumerate(script.guides):
            f = self._guide_force(i, g, t, pts)
            if f is not None and math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2) >= FORCE_EPS:
                out.append(AppliedForce(g.frame, _ZERO3, _frozen(f), self._guide_labels[i]))
        self._out = out
        return out

    def firmness(self, i: int) -> float:
        """Guide i's escalation E, N (0 when it does not escalate)."""
        return self._firmness[i]

    def _guide_force(
        self, i: int, g: GuideSpec, t: float, points: Mapping[str, PointState]
    ) -> tuple[float, float, float] | None:
        w = fade(t, g.start, g.stop, g.ramp)
        if w == 0.0:
            return None
        if g.frame not in points:
            raise ValueError(
                f"guide[{i}] acts on frame {g.frame!r} at t={t}, but points has only "
                f"{sorted(points)}"
            )
        pos, vel, ref = points[g.frame]
        x = _floats3(pos)
        xdot = _floats3(vel)
        if g.target is not None:
            x_d = g.target
        else:
            if ref is None:
                raise ValueError(f"guide[{i}] has an offset but frame {g.frame!r} has no ref_pos")
            o = g.offset  # (3,)
            if o is None:  # the script reader makes each guide give a target or an offset
                raise ValueError(f"guide[{i}] has neither a target nor an offset")
            x_d = (float(ref[0]) + o[0], float(ref[1]) + o[1], float(ref[2]) + o[2])
        E = self._firmness[i]
        s = 1.0 + E / g.max_force if g.max_force > 0 else 1.0
        f = spring_force(x_d, x, xdot, g.stiffness, g.damping, g.max_force, s)
        if g.escalate > 0.0:
            e0, e1, e2 = x_d[0] - x[0], x_d[1] - x[1], x_d[2] - x[2]
            err = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            if err > g.escalate_above:
                self._firmness[i] = min(E + g.escalate * self.dt, g.escalate_max - g.max_force)
        return (w * f[0], w * f[1], w * f[2])
