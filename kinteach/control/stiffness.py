"""The refinement tube's nonlinear stiffness ([Lee2011] eqs. 8-10).

Scalar force law (eq. 8), with ``chi = (k0, kl, Fmax, delta)``::

    f(x)   = Fmax tanh(k0 x / Fmax) + f_l(x)
    f_l(x) = 0                                                   |x| <  delta
           = sign(x) Fmax ln(cosh(kl (|x| - delta) / Fmax))      |x| >= delta

**Which reading.** The extracted text prints ``f_l = sign(x) ln(cosh(kl (delta - |x|)))`` (and
``tau_max`` for ``Fmax`` inside the tanh). ``ln cosh`` of a quantity with units is meaningless and
would make the wall force independent of ``Fmax``; scaling by ``Fmax`` (docs/design.md 4.6)
fixes the units (N or Nm) and keeps the wall *soft*: ``ln cosh`` is even, so ``delta - |x|`` and
``|x| - delta`` agree, ``f_l`` and ``f_l'`` vanish at ``|x| = delta`` (f is C^1 there), and since
``ln cosh u = |u| - ln 2 + ln(1 + e^{-2|u|})`` the wall force grows with slope ``kl`` far out:
``f'(x) -> kl`` as ``|x| -> inf``. Inside, ``f'(0) = k0`` (stiff at the reference) and the tanh
saturates at ``Fmax`` (the "coaching area": almost no stiffness, a constant pull back).

Derivative and potential ``V_s(x) = int_0^x f`` (closed form, even in x)::

    f'(x)  = k0 sech^2(k0 x / Fmax) + [|x| >= delta] kl tanh(kl (|x| - delta) / Fmax)
    V_s(x) = (Fmax^2 / k0) ln cosh(k0 x / Fmax)
           + [|x| >= delta] (Fmax^2 / kl) L(kl (|x| - delta) / Fmax)
    L(u)   = int_0^u ln cosh v dv = u^2 / 2 - u ln 2 + Li2(-e^{-2u}) / 2 + pi^2 / 24     (u >= 0)

(``d/du Li2(-e^{-2u}) / 2 = ln(1 + e^{-2u})`` and ``Li2(-1) = -pi^2 / 12``); ``Li2(z)`` is
``scipy.special.spence(1 - z)``.

The Cartesian stiffness term (eqs. 9-10) on frame errors: :func:`tube_torque` and
:func:`tube_stiffness_matrix` below.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kinteach.control.orientation import angle_axis_floats, rotation_angle_axis
from kinteach.errors import InputError

LN2 = math.log(2.0)
_PI2_24 = math.pi**2 / 24.0


def _logcosh(u: float) -> float:
    """``ln cosh u`` without overflow (scalar)."""
    u = abs(u)
    return u + math.log1p(math.exp(-2.0 * u)) - LN2


def _sech2(u: float) -> float:
    """``sech^2 u = 4 e^{-2|u|} / (1 + e^{-2|u|})^2`` without overflow (scalar)."""
    z = math.exp(-2.0 * abs(u))
    return 4.0 * z / ((1.0 + z) * (1.0 + z))


def tube_force(x: float, k0: float, kl: float, Fmax: float, delta: float) -> tuple[float, float]:
    """``(f(x), f(x) / x)`` of [Lee2011] eq. 8 for a norm ``x >= 0``, N (Nm) and N/m (Nm/rad).

    ``f / x`` is the tangential stiffness of a potential on a norm; it tends to ``k0`` at
    ``x = 0`` (its series ``k0 (1 - u^2 / 3)``, ``u = k0 x / Fmax``, below ``u = 1e-6``). The
    compiled form is ``tube_force_c`` in ``kinteach/native/_kernels.c``, operation for operation.
    """
    u = k0 * x / Fmax
    f = Fmax * math.tanh(u)
    g = k0 * (1.0 - u * u / 3.0) if u < 1e-6 else f / x  # f / x -> k0 at 0
    if x >= delta and x > 0.0:
        wall = Fmax * _logcosh(kl * (x - delta) / Fmax)  # the soft wall f_l
        f += wall
        g += wall / x
    return f, g


def tube_slope(x: float, k0: float, kl: float, Fmax: float, delta: float) -> float:
    """``f'(x)`` of eq. 8 for a norm ``x >= 0``: the radial stiffness, N/m or Nm/rad."""
    k = k0 * _sech2(k0 * x / Fmax)
    if x >= delta:
        k += kl * math.tanh(kl * (x - delta) / Fmax)
    return k


def _np_logcosh(u: np.ndarray) -> np.ndarray:
    a = np.abs(u)
    return a + np.log1p(np.exp(-2.0 * a)) - LN2


def logcosh_integral(u: np.ndarray | float) -> np.ndarray:
    """``L(u) = int_0^u ln cosh v dv`` for ``u >= 0`` in closed form (dilogarithm)."""
    from scipy.special import spence

    u = np.asarray(u, dtype=float)
    # Li2(-e^{-2u}) = spence(1 + e^{-2u}); the O(1) terms cancel for small u, where the series
    # of ln cosh v = v^2/2 - v^4/12 + ... integrates to u^3/6 - u^5/60 (next term u^7/315).
    closed = 0.5 * u * u - LN2 * u + 0.5 * spence(1.0 + np.exp(-2.0 * u)) + _PI2_24
    u3 = u * u * u
    return np.where(u < 1e-3, u3 / 6.0 - u3 * u * u / 60.0, closed)


@dataclass(frozen=True, slots=True)
class TubeStiffness:
    """Parameters ``chi = (k0, kl, Fmax, delta)`` of [Lee2011] eq. 8, and the force law.

    Attributes:
        k0: stiffness at the reference, N/m (translation) or Nm/rad (rotation).
        kl: far-out stiffness of the tube wall, same units.
        Fmax: saturation force (N) or torque (Nm) of the tanh part.
        delta: tube radius, m or rad (0: no coaching area beyond the tanh; inf: no wall).
    """

    k0: float
    kl: float
    Fmax: float
    delta: float

    def __post_init__(self) -> None:
        for name in ("k0", "kl", "Fmax", "delta"):
            value = getattr(self, name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                v = math.nan
            if name == "delta":
                ok, allowed = v >= 0.0, ">= 0 (m or rad; inf allowed)"
            else:
                ok, allowed = math.isfinite(v) and v > 0.0, "a finite number > 0"
            if not ok:  # NaN fails both comparisons
                raise InputError(f"tube stiffness {name} = {value!r}: must be {allowed}")
            object.__setattr__(self, name, v)

    # --- the law on one float (the one form of eq. 8 in Python: tube_force, tube_slope) -------
    def force_scalar(self, x: float) -> float:
        """``f(x)`` (eq. 8) for a float x, N or Nm (odd in x)."""
        return math.copysign(tube_force(abs(x), self.k0, self.kl, self.Fmax, self.delta)[0], x)

    def stiffness_scalar(self, x: float) -> float:
        """``df/dx`` for a float x, N/m or Nm/rad (even in x)."""
        return tube_slope(abs(x), self.k0, self.kl, self.Fmax, self.delta)

    def force_over_x_scalar(self, x: float) -> float:
        """``f(x) / x`` (the tangential stiffness of a potential on a norm); ``k0`` at x = 0."""
        return tube_force(abs(x), self.k0, self.kl, self.Fmax, self.delta)[1]

    # --- elementwise (the same law per element) -----------------------------------------------
    def force(self, x: np.ndarray | float) -> np.ndarray:
        """``f(x)`` (eq. 8), elementwise, N or Nm."""
        x = np.asarray(x, dtype=float)
        return np.array([self.force_scalar(v) for v in x.ravel().tolist()]).reshape(x.shape)

    def stiffness(self, x: np.ndarray | float) -> np.ndarray:
        """``df/dx``, elementwise, N/m or Nm/rad."""
        x = np.asarray(x, dtype=float)
        return np.array([self.stiffness_scalar(v) for v in x.ravel().tolist()]).reshape(x.shape)

    def potential(self, x: np.ndarray | float) -> np.ndarray:
        """``V_s(x) = int_0^x f`` in closed form, elementwise, J (N m or Nm rad)."""
        x = np.asarray(x, dtype=float)
        k0, kl, F, delta = self.k0, self.kl, self.Fmax, self.delta
        outside = np.maximum(np.abs(x) - delta, 0.0)
        return (F * F / k0) * _np_logcosh(k0 * x / F) + (F * F / kl) * logcosh_integral(
            kl * outside / F
        )


# --- Cartesian potentials on frame errors ([Lee2011] eqs. 9-10) --------------------------------


class FrameError(NamedTuple):
    """One reference frame of the tube controller at the current configuration.

    Attributes:
        J: (6, nv) world-aligned frame Jacobian, rows ``[v; omega]`` (Pinocchio
            ``LOCAL_WORLD_ALIGNED``).
        p: (3,) frame position, m. p_d: (3,) desired position (FK of ``q_d``), m.
        R: (3, 3) frame rotation. R_d: (3, 3) desired rotation (either may be None when
            ``rotation`` is None).
        translation: ``chi_t`` for ``e_t = ||p - p_d||``, or None (no translation potential).
        rotation: ``chi_r`` for ``e_r = ||log(R_d^T R)||`` (the angle), or None.
    """

    J: np.ndarray
    p: np.ndarray | None
    p_d: np.ndarray | None
    R: np.ndarray | None
    R_d: np.ndarray | None
    translation: TubeStiffness | None
    rotation: TubeStiffness | None


def _half_cot_ratio(theta: float) -> float:
    """``(theta / 2) cot(theta / 2)``: 1 at 0, 0 at pi (the SO(3) tangential factor)."""
    if theta < 1e-4:
        return 1.0 - theta * theta / 12.0
    h = 0.5 * theta
    return h * math.cos(h) / math.sin(h)


def _radial_tangential_flat(
    k_r: float, k_t: float, a: tuple[float, float, float]
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """(3, 3) ``k_r a a^T + k_t (I - a a^T)`` as its 9 entries in row order (plain floats are
    faster than numpy here; one indexed write per damping update)."""
    ax, ay, az = a
    dk = k_r - k_t
    xy, xz, yz = dk * ax * ay, dk * ax * az, dk * ay * az
    return (k_t + dk * ax * ax, xy, xz, xy, k_t + dk * ay * ay, yz, xz, yz, k_t + dk * az * az)


Gains = tuple[float, float, float]  # (k0, kl, Fmax) of eq. 8


def translation_hessian(
    e: float, d: tuple[float, float, float], gains: Gains, delta: float
) -> tuple[float, ...]:
    """Hessian (3, 3), row order, of ``V_s(||p - p_d||)`` at ``e = ||d||``, ``d = p - p_d`` [m]:
    ``f'(e) n n^T + f(e)/e (I - n n^T)``, ``n = d / e`` (radial ``f'``, ``k0`` at e = 0), N/m."""
    k0, kl, Fmax = gains
    _f, g = tube_force(e, k0, kl, Fmax, delta)
    kr = tube_slope(e, k0, kl, Fmax, delta) if e > 0.0 else g
    n = (d[0] / e, d[1] / e, d[2] / e) if e > 0.0 else (0.0, 0.0, 0.0)
    return _radial_tangential_flat(kr, g, n)


def rotation_hessian(
    theta: float, a: tuple[float, float, float], gains: Gains, delta: float
) -> tuple[float, ...]:
    """Symmetric Hessian (3, 3), row order, of ``V_s(theta)`` along world angular velocities at
    angle ``theta`` [rad] and axis ``a``: ``f' a a^T + f/theta (theta/2) cot(theta/2) (I - a
    a^T)`` (see :func:`_frame_wrench`), Nm/rad."""
    k0, kl, Fmax = gains
    _f, g = tube_force(theta, k0, kl, Fmax, delta)
    kt = g * _half_cot_ratio(theta)  # tangential
    kr = tube_slope(theta, k0, kl, Fmax, delta) if theta > 0.0 else kt
    return _radial_tangential_flat(kr, kt, a)


def _frame_wrench(fe: FrameError, hessian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Gradient ``w = [f(e_t) n; f(e_r) a]`` (6,) of ``V_c`` w.r.t. the frame twist and the
    (6, 6) symmetric Cartesian Hessian ``H`` (None unless ``hessian``).

    Translation: ``n = (p - p_d) / e_t``, Hessian ``f'(e_t) n n^T + f(e_t)/e_t (I - n n^T)``
    (radial / tangential). Rotation: ``E = R R_d^T = exp(e_r [a]_x)`` (world frame; same angle as
    ``R_d^T R``); ``d e_r = a . omega`` for a world angular velocity, so the gradient is
    ``f(e_r) a``; the Hessian along ``exp([omega]_x) E`` is ``[f' a a^T + f/e_r (I - a a^T)]
    J_l^{-1}(e_r a)``, whose symmetric part is ``f'(e_r) a a^T + f(e_r)/e_r (e_r/2) cot(e_r/2)
    (I - a a^T)`` -- the tangential term ``f/e`` times ``(e/2) cot(e/2)`` (1 at 0). The
    symmetric part is what is used (the skew part does no work in a quadratic form).
    """
    w = [0.0] * 6
    H = np.zeros((6, 6)) if hessian else None
    chi = fe.translation
    if chi is not None:
        assert fe.p is not None and fe.p_d is not None  # given with a translation potential
        px, py, pz = fe.p.tolist()
        qx, qy, qz = fe.p_d.tolist()
        dx, dy, dz = px - qx, py - qy, pz - qz
        e = math.sqrt(dx * dx + dy * dy + dz * dz)
        g = chi.force_over_x_scalar(e)  # f(e) / e, k0 at e = 0
        w[0], w[1], w[2] = g * dx, g * dy, g * dz
        if H is not None:
            gains = (chi.k0, chi.kl, chi.Fmax)
            H[:3, :3] = np.reshape(translation_hessian(e, (dx, dy, dz), gains, chi.delta), (3, 3))
    chi = fe.rotation
    if chi is not None:
        assert fe.R is not None and fe.R_d is not None  # given with a rotation potential
        theta, a = angle_axis_floats(fe.R @ fe.R_d.T)
        f = chi.force_scalar(theta)
        w[3], w[4], w[5] = f * a[0], f * a[1], f * a[2]
        if H is not None:
            gains = (chi.k0, chi.kl, chi.Fmax)
            H[3:, 3:] = np.reshape(rotation_hessian(theta, a, gains, chi.delta), (3, 3))
    return np.array(w), H


def tube_torque(frames: Sequence[FrameError]) -> np.ndarray:
    """Stiffness torque ``s(q, q_d) = d/dq sum_i V_c,i(q)`` ([Lee2011] eqs. 9-10), (nv,) Nm.

    ``V_c,i = V_s(e_t,i; chi_t,i) + V_s(e_r,i; chi_r,i)`` and ``s = sum_i J_i^T w_i`` with
    ``w_i = [f(e_t) n; f(e_r) a]`` (see :func:`_frame_wrench`). At zero error ``n`` and ``a`` are
    undefined but ``f(0) = 0``: the term is 0, computed without NaN. The controller applies
    ``-s`` ([Lee2011] eq. 7).
    """
    s = None
    for fe in frames:
        term = fe.J.T @ _frame_wrench(fe, hessian=False)[0]  # (nv,)
        s = term if s is None else s + term
    if s is None:
        raise ValueError("tube_torque needs at least one frame")
    return s


def tube_stiffness_matrix(frames: Sequence[FrameError]) -> np.ndarray:
    """``K ~ ds/dq`` in Gauss-Newton form ``sum_i J_i^T H_i J_i``, (nv, nv) Nm/rad, symmetric PSD.

    ``H_i`` is the symmetric Cartesian Hessian of ``V_c,i`` (radial stiffness ``f'(e)``,
    tangential ``f(e)/e``, times ``(e/2) cot(e/2)`` for rotations; :func:`_frame_wrench`). The
    dropped term ``sum_i (dJ_i^T/dq) w_i`` vanishes at zero error and is ``O(f)`` elsewhere; it
    is not PSD in general, which the double diagonalization of :mod:`~kinteach.control.damping`
    needs. ``f' >= 0`` and ``f/e >= 0`` make every ``H_i`` PSD.
    """
    return tube_terms(frames)[1]


def tube_terms(frames: Sequence[FrameError]) -> tuple[np.ndarray, np.ndarray]:
    """``(s, K)`` of :func:`tube_torque` and :func:`tube_stiffness_matrix` in one pass."""
    if not frames:
        raise ValueError("tube_terms needs at least one frame")
    ws, HJs = [], []
    for fe in frames:
        w_i, H_i = _frame_wrench(fe)
        ws.append(w_i)
        HJs.append(H_i @ fe.J)  # (6, nv)
    JT = np.concatenate([fe.J for fe in frames]).T  # (nv, 6m)
    K = JT @ np.concatenate(HJs)  # (nv, nv) = sum_i J_i^T H_i J_i
    return JT @ np.concatenate(ws), 0.5 * (K + K.T)


def tube_potential(frames: Sequence[FrameError]) -> float:
    """``sum_i V_c,i`` ([Lee2011] eq. 9), J."""
    V = 0.0
    for fe in frames:
        if fe.translation is not None:
            assert fe.p is not None and fe.p_d is not None  # given with a translation potential
            V += float(fe.translation.potential(float(np.linalg.norm(fe.p - fe.p_d))))
        if fe.rotation is not None:
            assert fe.R is not None and fe.R_d is not None  # given with a rotation potential
            theta, _ = rotation_angle_axis(fe.R @ fe.R_d.T)
            V += float(fe.rotation.potential(theta))
    return V
