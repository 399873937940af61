"""Twice-differentiable references from sampled trajectories, read at 1 kHz in O(1).

A generated primitive trajectory (``t`` (T,), values (T, D)) becomes a cubic spline
(``kinteach.spline.CubicSpline``: scipy's ``CubicSpline`` in numpy; C2: position, velocity and
acceleration continuous inside),
evaluated once on the control grid ``t[0] + k dt``; ``at(t)`` then indexes that table (~1 us)
and falls back to the spline for a time off the grid. Before ``t[0]`` the reference holds the
first sample, after ``t[-1]`` the last one, with zero velocity and acceleration.

Boundary condition: ``"clamped"`` (default) makes the spline's velocity zero at both ends so the
holds join it with continuous velocity (generated primitives start and end at rest; if one does
not, the spline bends over the first and last sample intervals only). ``"natural"`` and
``"not-a-knot"`` are scipy's other choices (then the velocity may jump at the holds).

Arrays returned by ``at`` are read-only views into the table: copy before modifying.
"""

from __future__ import annotations

import numpy as np

from kinteach.errors import InputError
from kinteach.spline import CubicSpline


class SampledReference:
    """Reference ``(x_d, xd_d, xdd_d)`` from samples ``t`` (T,) [s] and ``X`` (T, D).

    ``dt`` [s] is the control period of the table (default 1 ms).
    """

    __slots__ = ("_A", "_P", "_V", "_dt", "_k_end", "_spline", "_t0", "_t_end", "_zero", "dim")

    def __init__(
        self, t: np.ndarray, X: np.ndarray, *, dt: float = 1e-3, bc_type: str = "clamped"
    ) -> None:
        t = np.asarray(t, dtype=float)
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[:, None]
        if t.ndim != 1 or X.ndim != 2 or X.shape[0] != t.shape[0]:
            raise InputError(f"reference needs t (T,) and values (T, D); got {t.shape}, {X.shape}")
        if t.shape[0] < 2:
            raise InputError(f"reference needs at least 2 samples, got {t.shape[0]}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(X))):
            raise InputError("reference samples contain NaN or inf")
        if np.any(np.diff(t) <= 0.0):
            raise InputError("reference times t must be strictly increasing")
        if not (np.isfinite(dt) and dt > 0.0):
            raise InputError(f"reference dt must be a positive period, got {dt}")
        self._spline = CubicSpline(t, X, axis=0, bc_type=bc_type)
        self._t0 = float(t[0])
        self._t_end = float(t[-1])
        self._dt = float(dt)
        self._k_end = int(np.ceil((self._t_end - self._t0) / dt - 1e-9))
        grid = np.minimum(self._t0 + dt * np.arange(self._k_end + 1), self._t_end)  # (K+1,)
        self._P = self._frozen(self._spline(grid))  # (K+1, D)
        self._V = self._frozen(self._spline(grid, 1))  # (K+1, D)
        self._A = self._frozen(self._spline(grid, 2))  # (K+1, D)
        self._zero = self._frozen(np.zeros(X.shape[1]))
        self.dim = X.shape[1]

    @staticmethod
    def _frozen(a: np.ndarray) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=float)
        a.flags.writeable = False
        return a

    @property
    def t_start(self) -> float:
        """Time of the first sample [s]."""
        return self._t0

    @property
    def t_end(self) -> float:
        """Time of the last sample [s]; the reference holds after it."""
        return self._t_end

    @property
    def table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The precomputed (K+1, D) position, velocity and acceleration on the control grid."""
        return self._P, self._V, self._A

    def grid(self) -> np.ndarray:
        """Times (K+1,) [s] of the table's rows (the last one clipped to ``t_end``)."""
        return np.minimum(self._t0 + self._dt * np.arange(self._k_end + 1), self._t_end)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_d, xd_d, xdd_d)``, each (D,), at time ``t`` [s] (held outside the samples)."""
        if t <= self._t0:
            return self._P[0], self._zero, self._zero
        if t >= self._t_end:
            return self._P[-1], self._zero, self._zero
        s = (t - self._t0) / self._dt
        k = int(s + 0.5)
        if abs(s - k) < 1e-6:
            return self._P[k], self._V[k], self._A[k]
        sp = self._spline  # off the grid: evaluate the spline itself (~30 us)
        return sp(t), sp(t, 1), sp(t, 2)


class CartesianReference(SampledReference):
    """A frame position reference: ``positions`` (T, 3) [m] in the world frame at ``t`` (T,) [s].

    ``at(t) -> (p_d (3,) [m], v_d (3,) [m/s], a_d (3,) [m/s^2])``.
    """

    __slots__ = ()

    def __init__(
        self,
        t: np.ndarray,
        positions: np.ndarray,
        *,
        dt: float = 1e-3,
        bc_type: str = "clamped",
    ) -> None:
        positions = np.asarray(positions, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise InputError(f"Cartesian reference needs positions (T, 3), got {positions.shape}")
        super().__init__(t, positions, dt=dt, bc_type=bc_type)


class JointReference(SampledReference):
    """A joint reference: ``Q`` (T, nq) [rad] at ``t`` (T,) [s].

    ``at(t) -> (q_d (nq,) [rad], qd_d (nq,) [rad/s], qdd_d (nq,) [rad/s^2])``.
    """

    __slots__ = ()
