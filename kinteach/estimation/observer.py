"""Generalized-momentum observer of the external joint torque ([DeLuca2006]; [Saveriano2015] IV-B).

Continuous form, with ``p = M(q) qd`` the generalized momentum::

    r(t) = K_O (p(t) - p(0) - int_0^t (tau + C^T(q, qd) qd - g(q) + r) ds)

so that ``dr/dt = K_O (tau_e - r)``: ``r`` is ``tau_e`` through a first-order low-pass of
bandwidth ``K_O`` [1/s]. With ``C^T qd = Mdot qd - C qd`` and ``C qd + g = nle``, the integrand
is ``tau - nle + Mdot qd + r``. Discretized consistently with the simulator's semi-implicit
Euler step (``M_k (qd_k+1 - qd_k) = dt (tau_k + tau_e,k - nle_k)``) and ``Mdot qd`` as
``(M_k+1 - M_k) qd_k+1 / dt``, the integral form reduces to::

    r_k+1 = (1 - K_O dt) r_k + K_O (M_k (qd_k+1 - qd_k) - dt (tau_k - nle_k))     (*)

i.e. ``r_k+1 = (1 - K_O dt) r_k + K_O dt tau_e,k`` on the simulated robot: stable for
``K_O dt < 2``, without overshoot (monotone) for ``K_O dt < 1`` (docs/design.md 6). (*) needs no
Coriolis matrix; ``tests/estimation`` checks it against the textbook form with
``pin.computeCoriolisMatrix``.

Gain: ``DEFAULT_GAIN = 100 /s`` (``K_O dt = 0.1`` at 1 ms): a step of ``tau_e`` is reached
within 1 % after ``ln(100) / 100 = 46 ms`` (well inside the 0.2 s asked for), with a time
constant of 10 ms, short beside the teacher's 1 Hz force filters, while the residual still
averages model noise over ~10 samples. ``tau`` must be the torque actually applied (after the
actuator clamp); viscous joint damping ``D qd`` of the simulator, if any, is passed as
``damping`` (nv,) [Nm s/rad] and counted as a known torque ``-D qd``.
"""

from __future__ import annotations

import numpy as np

from kinteach.control.interface import DataViews, data_views

DEFAULT_GAIN = 100.0  # K_O [1/s]; see the module docstring


class MomentumObserver:
    """Discrete generalized-momentum observer (*) of the module docstring.

    ``MomentumObserver(model, dt, gain=DEFAULT_GAIN, damping=None)``: ``dt`` [s] the control
    period, ``gain`` ``K_O`` [1/s] with ``0 < K_O dt < 2`` (a ``ValueError`` otherwise; above 1
    the estimate overshoots, so values above 1 are refused too unless ``allow_overshoot``).
    """

    __slots__ = ("_D", "_Kdt", "_M", "_a", "_c", "_kernel", "_qd_prev", "_r", "_step", "_symv",
                 "_views", "dt", "gain")  # fmt: skip

    def __init__(
        self,
        model,
        dt: float,
        gain: float = DEFAULT_GAIN,
        *,
        damping: np.ndarray | None = None,
        allow_overshoot: bool = False,
    ) -> None:
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"MomentumObserver dt must be a positive period, got {dt}")
        limit = 2.0 if allow_overshoot else 1.0
        if not (np.isfinite(gain) and 0.0 < gain * dt < limit):
            raise ValueError(
                f"MomentumObserver gain K_O = {gain} /s gives K_O dt = {gain * dt:.3g}; "
                f"it must lie in (0, {limit:g}) ({'stable' if limit == 2 else 'no overshoot'})"
            )
        self.dt = float(dt)
        self.gain = float(gain)
        nv = model.nv
        self._D = None if damping is None else np.asarray(damping, dtype=float).reshape(nv)
        self._a = 1.0 - self.gain * self.dt  # 1 - K_O dt
        self._Kdt = self.gain * self.dt  # K_O dt
        self._r = np.zeros(nv)  # (nv,) current estimate of tau_e [Nm]
        self._M = np.zeros((nv, nv), order="F")  # M_k (nv, nv) of the previous step, upper valid
        self._qd_prev = None  # qd_k (nv,); None: no previous step
        self._c = None  # K_O dt (tau_k - nle_k) (nv,)
        from kinteach import native

        k = native.kernels()  # the whole step in C (in place), or None: the numpy step
        self._kernel = None if k is None else k.observer_step
        self._step = self._step_numpy if self._kernel is None else self._step_kernel  # once
        self._symv = None  # the numpy step's BLAS symv, imported by its first call
        self._views: DataViews | None = None  # views of the last step's data's M and nle

    def reset(self) -> None:
        """Forget the history: the next ``step`` restarts the observer with ``r = 0``."""
        self._r = np.zeros_like(self._r)
        self._qd_prev = None

    @property
    def tau_e(self) -> np.ndarray:
        """The current estimate ``r`` (nv,) [Nm]."""
        return self._r

    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, data) -> np.ndarray:
        """Update with the state ``q``, ``qd`` of this step and the torque ``tau`` (nv,) [Nm]
        applied from now to the next step; ``data`` (a ``pinocchio.Data``) holds fresh ``M`` and
        ``nle`` at (q, qd). They are read through views taken when a new ``data`` object first
        comes (``kinteach.control.interface.data_views``): its arrays must be filled in place.

        Returns the estimate (nv,) [Nm] of the external torque that acted over the last step.
        The C kernel's form or the numpy one, chosen at construction (``uses_kernel``).
        """
        return self._step(q, qd, tau, data)

    @property
    def uses_kernel(self) -> bool:
        """Whether ``step`` runs the C kernel ``observer_step`` (bound at construction)."""
        return self._kernel is not None

    def _step_kernel(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, data) -> np.ndarray:
        """``step`` by ``kinteach.native.observer_step``: (*) in place, in C."""
        kernel = self._kernel
        assert kernel is not None  # bound only when the kernels are built
        have = self._qd_prev is not None
        if not have:
            self._qd_prev, self._c = np.empty_like(self._r), np.empty_like(self._r)
        r = self._r.copy()  # a new array, as the numpy step returns: callers may keep it
        v = self._views = data_views(data, self._views)
        kernel(v.M, v.nle, qd, tau, self._D, self._M, self._qd_prev, r, self._c,
               self.gain, self._a, self._Kdt, have)  # fmt: skip
        self._r = r
        return r

    def _step_numpy(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, data) -> np.ndarray:
        """(*) in numpy (the reference for the kernel): ``M_k`` kept, BLAS ``symv``."""
        if self._symv is None:  # scipy.linalg is imported only where this form runs
            from scipy.linalg.blas import dsymv  # pyright: ignore[reportAttributeAccessIssue]

            self._symv = dsymv  # y <- alpha A x + beta y from A's upper triangle
        if self._qd_prev is not None:
            # (*): r <- (1 - K_O dt) r + K_O M_k (qd_k+1 - qd_k) - K_O dt (tau_k - nle_k)
            r = self._symv(self.gain, self._M, qd - self._qd_prev, self._a, self._r)  # (nv,)
            r -= self._c
            self._r = r
        tau_known = tau if self._D is None else tau - self._D * qd  # (nv,)
        v = self._views = data_views(data, self._views)
        np.copyto(self._M, v.M)  # M_k+1; symv reads its upper triangle (all crba fills)
        self._qd_prev = qd.copy()
        self._c = self._Kdt * (tau_known - v.nle)
        return self._r
