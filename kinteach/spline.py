"""Cubic interpolating splines in numpy: ``scipy.interpolate.CubicSpline``'s values, without
importing scipy.interpolate (whose import, through scipy.optimize and scipy.linalg, takes
longer than a short ``kinteach run``; docs/DEVELOPING.md, start-up).

For knots ``t_0 < ... < t_{n-1}`` with values ``y_i`` the spline is C2 and cubic on each
interval; with slopes ``m_i = p'(t_i)``, ``h_i = t_{i+1} - t_i`` and ``s_i = (y_{i+1} - y_i) /
h_i``, continuity of ``p''`` at the interior knots gives the tridiagonal system

    h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1} = 3 (h_i s_{i-1} + h_{i-1} s_i)

closed by the boundary condition: ``"clamped"`` ``m_0 = m_{n-1} = 0``; ``"natural"``
``p''(t_0) = p''(t_{n-1}) = 0``; ``"not-a-knot"`` ``p'''`` continuous at ``t_1`` and
``t_{n-2}`` (scipy's rows). On interval i, with ``u = x - t_i``, the cubic Hermite form is
``p = y_i + m_i u + c2 u^2 + c3 u^3``, ``c2 = (3 s_i - 2 m_i - m_{i+1}) / h_i``,
``c3 = (m_i + m_{i+1} - 2 s_i) / h_i^2``. Outside ``[t_0, t_{n-1}]`` the end cubics extrapolate
(as scipy's default). The tridiagonal system is solved by ``kinteach.native``'s
``tridiag_solve`` where the C kernels are built (a reference of 10^4 knots, a 10 s primitive at
1 kHz, is solved once per run), else by ``_thomas`` in Python floats, its reference: the same
steps in the same order. ``tests/test_spline.py`` checks values and derivatives against scipy,
and the two solves against each other.
"""

from __future__ import annotations

import numpy as np

BOUNDARY_CONDITIONS = ("clamped", "natural", "not-a-knot")


class CubicSpline:
    """``CubicSpline(t, y, axis=0, bc_type="clamped")``; ``spline(x, nu=0)`` gives the values
    (nu = 0), velocities (1) or accelerations (2) at x, shape ``x.shape + y.shape[1:]``.

    Args:
        t: (n,) strictly increasing knots, n >= 2 (n >= 4 for "not-a-knot").
        y: (n, ...) values at the knots (axis 0 only).
    """

    def __init__(self, t: np.ndarray, y: np.ndarray, axis: int = 0, bc_type: str = "clamped"):
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        if axis != 0:
            raise ValueError(f"axis must be 0, got {axis}")
        if bc_type not in BOUNDARY_CONDITIONS:
            raise ValueError(f"bc_type must be one of {BOUNDARY_CONDITIONS}, got {bc_type!r}")
        n = t.shape[0]
        least = 4 if bc_type == "not-a-knot" else 2
        if t.ndim != 1 or n < least or y.shape[0] != n:
            raise ValueError(
                f"need t of shape (n,) with n >= {least} for {bc_type!r} and y of shape (n, ...);"
                f" got t {t.shape}, y {y.shape}"
            )
        h = np.diff(t)  # (n-1,)
        if not np.all(h > 0):
            raise ValueError("t must be strictly increasing")
        Y = y.reshape(n, -1)  # (n, D)
        s = np.diff(Y, axis=0) / h[:, None]  # (n-1, D) secant slopes
        m = _slopes(h, s, t, bc_type)  # (n, D)
        self.x = t
        self._shape = y.shape[1:]
        self._c0 = Y[:-1]
        self._c1 = m[:-1]
        self._c2 = (3.0 * s - 2.0 * m[:-1] - m[1:]) / h[:, None]
        self._c3 = (m[:-1] + m[1:] - 2.0 * s) / (h * h)[:, None]

    def __call__(self, x: np.ndarray | float, nu: int = 0) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        i = np.clip(np.searchsorted(self.x, x.ravel(), side="right") - 1, 0, len(self.x) - 2)
        u = (x.ravel() - self.x[i])[:, None]  # (k, 1)
        c0, c1, c2, c3 = self._c0[i], self._c1[i], self._c2[i], self._c3[i]  # (k, D)
        if nu == 0:
            v = c0 + u * (c1 + u * (c2 + u * c3))
        elif nu == 1:
            v = c1 + u * (2.0 * c2 + 3.0 * u * c3)
        elif nu == 2:
            v = 2.0 * c2 + 6.0 * u * c3
        else:
            raise ValueError(f"nu must be 0, 1 or 2, got {nu}")
        return v.reshape(x.shape + self._shape)


def _slopes(h: np.ndarray, s: np.ndarray, t: np.ndarray, bc_type: str) -> np.ndarray:
    """(n, D) knot slopes m solving the tridiagonal system of the module docstring."""
    n, D = len(h) + 1, s.shape[1]
    lower = np.zeros(n)  # lower[i]: coefficient of m_{i-1} in row i
    diag = np.ones(n)
    upper = np.zeros(n)  # upper[i]: coefficient of m_{i+1} in row i
    rhs = np.zeros((n, D))
    lower[1:-1] = h[1:]
    diag[1:-1] = 2.0 * (h[:-1] + h[1:])
    upper[1:-1] = h[:-1]
    rhs[1:-1] = 3.0 * (h[1:, None] * s[:-1] + h[:-1, None] * s[1:])
    if bc_type == "natural":
        diag[0], upper[0], rhs[0] = 2.0, 1.0, 3.0 * s[0]
        lower[-1], diag[-1], rhs[-1] = 1.0, 2.0, 3.0 * s[-1]
    elif bc_type == "not-a-knot":
        d0 = t[2] - t[0]
        diag[0], upper[0] = h[1], d0
        rhs[0] = ((h[0] + 2.0 * d0) * h[1] * s[0] + h[0] ** 2 * s[1]) / d0
        d1 = t[-1] - t[-3]
        lower[-1], diag[-1] = d1, h[-2]
        rhs[-1] = (h[-1] ** 2 * s[-2] + (2.0 * d1 + h[-1]) * h[-2] * s[-1]) / d1
    # "clamped": rows 0 and n-1 are m = 0 (diag 1, rhs 0) as initialised
    from kinteach import native

    k = native.kernels()
    if k is None:
        return _thomas(lower, diag, upper, rhs)
    m = np.empty_like(rhs)
    k.tridiag_solve(lower, diag, upper, rhs, m)  # _thomas's steps in C
    return m


def _thomas(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Solve the tridiagonal system (sub a, diagonal b, super c; (n, D) right-hand sides) by
    forward elimination and back substitution (the systems here are diagonally dominant), in
    Python floats: n is a trajectory's sample count, D a few dims, so per-row numpy calls would
    cost more than the arithmetic."""
    n = len(b)
    al, bl, cl = a.tolist(), b.tolist(), c.tolist()
    cp = [0.0] * n  # modified super-diagonal
    w = [0.0] * n  # pivots
    w[0] = bl[0]
    cp[0] = cl[0] / w[0]
    for i in range(1, n):
        w[i] = bl[i] - al[i] * cp[i - 1]
        cp[i] = cl[i] / w[i]
    x = np.empty_like(d)
    for k in range(d.shape[1]):
        dk = d[:, k].tolist()
        dp = [0.0] * n
        dp[0] = dk[0] / w[0]
        for i in range(1, n):
            dp[i] = (dk[i] - al[i] * dp[i - 1]) / w[i]
        for i in range(n - 2, -1, -1):
            dp[i] -= cp[i] * dp[i + 1]
        x[:, k] = dp
    return x
