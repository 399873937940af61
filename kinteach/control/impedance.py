"""Cartesian impedance control of one frame: the compliant baseline ([Saveriano2015] V, fn. 3).

::

    F   = S (x_d - x) + D (xd_d - xd)                 translation, S = 200 I, D = 2 d sqrt(200) I
    m   = K_r e_R - D_r w                             rotation, e_R = log3(R_d R^T) (world)
    tau = g(q) + B qd + Jv^T F + N_p^T Jw^T m + N^T tau_0      orientation "lower" (default)
    tau = g(q) + B qd + Jv^T F + Jw^T m + N^T tau_0            orientation "pose"
    tau_0 = K_n (q_rest - q) - D_n qd                 posture / null-space damping
    N^T   = I - J^T (J J^T + lambda^2 I)^-1 J         J = [Jv; Jw] (6, nv)
    N_p^T = I - Jv^T (Jv Jv^T + lambda^2 I)^-1 Jv     the position task's null space

``B qd`` compensates the joint damping the robot's model declares (URDF ``<dynamics damping>``
or robot.toml), as ``g`` compensates gravity: uncompensated, 1 N m s/rad per joint (TIAGo, Talos)
lags the frame by ~0.13 s times its speed. It is zero on the shipped robots.
``S``, ``D``: [Saveriano2015] footnote 3, ``S = 200 I`` N/m, ``D = 2 d sqrt(200) I`` N s/m with
``d = 0.7`` (the paper's unit-mass form). The paper gives no rotational or null-space terms; a
7-DoF arm needs both or it turns and drifts, so (documented choices, not the paper's):
``K_r = 20`` Nm/rad, ``D_r = 2`` Nm s/rad (damping ratio ~1 on ~0.05 kg m^2 of wrist inertia
with armature) hold the orientation at its value at ``reset``; ``K_n = 5`` Nm/rad,
``D_n = 2`` Nm s/rad hold the posture at ``q_rest`` (the start configuration) inside the task's
null space (projector of the damped pseudo-inverse, ``lambda = 1e-3`` m). In static equilibrium
``J^+T N^T = 0``, so a steady force ``f`` at the frame displaces it by ``f / S`` exactly (up to
the damping lambda): the null-space term does not stiffen the task.

Orientation below the position (``orientation = "lower"``, for a primitive that gives the
frame's position only): the rotational spring and damper act through ``N_p^T``, the torque-level
null-space projector of the position task (the same damped form as ``N``). ``Jv^+T N_p^T = 0``,
so in static equilibrium the orientation term exerts no force along the position task: a 6-DoF
arm whose path cannot keep ``R_d`` settles on the path (the position error goes to 0) and turns
as little as that allows, instead of splitting the difference between the two springs; where
both can be met (a 7-DoF arm, a reachable pose) the equilibrium is the same as with ``"pose"``
(``F = 0`` and then ``m = 0``). ``"pose"`` keeps the two in one 6-D task (a primitive that
carries the orientation).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from kinteach.control.interface import ControllerContext, data_views
from kinteach.control.reference import CartesianReference

STIFFNESS = 200.0  # S [N/m], [Saveriano2015] footnote 3
DAMPING_RATIO = 0.7  # d, [Saveriano2015] footnote 3
ROT_STIFFNESS = 20.0  # K_r [Nm/rad]
ROT_DAMPING = 2.0  # D_r [Nm s/rad]
NULL_STIFFNESS = 5.0  # K_n [Nm/rad]
NULL_DAMPING = 2.0  # D_n [Nm s/rad]
NULL_LAMBDA = 1e-3  # lambda [m] of the null-space projectors' damped inverse
ORIENTATIONS = ("lower", "pose", "auto")  # ``orientation``; "auto" (a run's choice) = "lower"


class CartesianImpedanceController:
    """Cartesian impedance on frame ``frame_id`` following ``reference`` (positions), with the
    orientation held at its value at ``reset`` (or ``R_ref`` (3, 3) if given) and the posture at
    ``q_rest`` (default: ``q0`` of ``reset``); ``orientation``: ``"lower"`` (the orientation in
    the position task's null space) or ``"pose"`` (one 6-D task). Gains: see the module
    docstring; ``stiffness`` and
    ``damping_ratio`` default to the robot's ``[gains] cartesian_stiffness`` /
    ``cartesian_damping_ratio`` or to footnote 3's 200 N/m and 0.7."""

    name = "impedance"

    def __init__(
        self,
        ctx: ControllerContext,
        frame: str,
        frame_id: int,
        reference: CartesianReference,
        *,
        stiffness: float | None = None,
        damping_ratio: float | None = None,
        rot_stiffness: float = ROT_STIFFNESS,
        rot_damping: float = ROT_DAMPING,
        null_stiffness: float = NULL_STIFFNESS,
        null_damping: float = NULL_DAMPING,
        R_ref: np.ndarray | None = None,
        q_rest: np.ndarray | None = None,
        orientation: str = "lower",
    ) -> None:
        gains = getattr(ctx.robot, "gains", None) or {}
        S = float(gains.get("cartesian_stiffness", STIFFNESS) if stiffness is None else stiffness)
        d = float(
            gains.get("cartesian_damping_ratio", DAMPING_RATIO)
            if damping_ratio is None
            else damping_ratio
        )
        for name, value in (
            ("stiffness", S),
            ("damping_ratio", d),
            ("rot_stiffness", rot_stiffness),
            ("rot_damping", rot_damping),
            ("null_stiffness", null_stiffness),
            ("null_damping", null_damping),
        ):
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"impedance {name} must be finite and >= 0, got {value}")
        if orientation not in ORIENTATIONS:
            raise ValueError(
                f"impedance orientation {orientation!r}: must be one of {', '.join(ORIENTATIONS)}"
            )
        self.orientation_lower = orientation != "pose"
        self.ctx = ctx
        self.frame = frame
        self.frame_id = frame_id
        self.reference = reference
        self.S = S  # [N/m]
        self.D = float(2.0 * d * np.sqrt(S))  # [N s/m], [Saveriano2015] fn. 3 (unit-mass form)
        self.K_r, self.D_r = float(rot_stiffness), float(rot_damping)
        self.K_n, self.D_n = float(null_stiffness), float(null_damping)
        self._R_fixed = None if R_ref is None else np.asarray(R_ref, dtype=float)
        self._R_d = self._R_fixed
        self._q_rest_given = None if q_rest is None else np.asarray(q_rest, dtype=float)
        self._q_rest = self._q_rest_given
        self._lam2I = NULL_LAMBDA**2 * np.eye(6)
        self._lam2I3 = NULL_LAMBDA**2 * np.eye(3)
        self._p_d = reference.at(reference.t_start)[0]
        self._err = np.zeros(3)
        import pinocchio as pin

        self._jacobian = pin.getFrameJacobian
        self._log3 = pin.log3
        self._LWA = pin.LOCAL_WORLD_ALIGNED
        self._dposv = None  # scipy's LAPACK dposv, imported by the first numpy step
        B = np.array(ctx.model.damping, dtype=float)  # (nv,) viscous joint damping [N m s/rad]
        self._B = B if np.any(B != 0.0) else None  # compensated like gravity (0: skipped)
        self._bind_law()

    def _bind_law(self) -> None:
        """Choose the law's form once (at construction and at each ``reset``): the C kernel
        ``impedance_tau`` when built, else ``_step_numpy`` (the reference)."""
        from kinteach import native

        k = native.kernels()
        self._kernel = None if k is None else k.impedance_tau
        self._law = self._step_numpy if self._kernel is None else self._step_kernel
        # (p (3,), R (3, 3)): views into data.oMf[frame_id]; Pinocchio updates it in place
        oMf = self.ctx.data.oMf[self.frame_id]
        self._pose_views = (oMf.translation, oMf.rotation)
        self._g = data_views(self.ctx.data).g  # (nv,) a view, fresh each step

    @property
    def uses_kernel(self) -> bool:
        """Whether ``step`` runs the C kernel (bound at construction and reset)."""
        return self._kernel is not None

    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        import pinocchio as pin

        model = self.ctx.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, np.asarray(q0, dtype=float))
        if self._R_fixed is None:
            self._R_d = data.oMf[self.frame_id].rotation.copy()
        given = self._q_rest_given
        self._q_rest = np.array(q0, dtype=float) if given is None else given
        self._bind_law()

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torque (nv,) [Nm] of the module docstring's law, in the form bound at
        construction or ``reset`` (after the Jacobian one C call, or ``_step_numpy``)."""
        if self._R_d is None or self._q_rest is None:
            self.reset(t, q, qd)
        return self._law(t, q, qd)

    def _step_kernel(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The law by ``kinteach.native.impedance_tau`` (the same formulas as ``_step_numpy``)."""
        kernel = self._kernel
        assert kernel is not None  # bound only when the kernels are built
        data = self.ctx.data
        p_d, v_d, _a_d = self.reference.at(t)  # (3,) each
        J = self._jacobian(self.ctx.model, data, self.frame_id, self._LWA)  # (6, nv)
        p, R = self._pose_views
        tau = np.empty(q.shape[0])  # (nv,)
        e_p = np.empty(3)  # (3,) [m]
        kernel(
            J,
            q,
            qd,
            p,
            R,
            p_d,
            v_d,
            self._R_d,
            self._q_rest,
            self._g if self._B is None else self._g + self._B * qd,
            self.S,
            self.D,
            self.K_r,
            self.D_r,
            self.K_n,
            self.D_n,
            NULL_LAMBDA**2,
            tau,
            e_p,
            self.orientation_lower,
        )
        self._p_d, self._err = p_d, e_p
        return tau

    def _step_numpy(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The law in numpy (the reference for the C kernel): the 6x6 SPD solve by LAPACK
        ``dposv``, the 6-vector wrench in Python floats, numpy only for the
        (6, nv) products."""
        if self._dposv is None:  # scipy.linalg is imported only where this form runs
            from scipy.linalg.lapack import dposv  # pyright: ignore[reportAttributeAccessIssue]

            self._dposv = dposv
        data = self.ctx.data
        p_d, v_d, _a_d = self.reference.at(t)  # (3,) each
        oMf = data.oMf[self.frame_id]
        J = self._jacobian(self.ctx.model, data, self.frame_id, self._LWA)  # (6, nv)
        xd = J @ qd  # (6,) [v; w]
        e_p = p_d - oMf.translation  # (3,)
        e_R = self._log3(self._R_d @ oMf.rotation.T)  # (3,)
        tau0 = self.K_n * (self._q_rest - q) - self.D_n * qd  # (nv,)
        # N^T tau0 = tau0 - J^T (J J^T + lambda^2 I)^-1 J tau0
        A = J @ J.T + self._lam2I  # (6, 6) SPD; A.T is the same matrix in Fortran order
        _c, y, info = self._dposv(A.T, J @ tau0, overwrite_a=1, overwrite_b=1)  # y (6,)
        if info != 0:  # J J^T + lambda^2 I is SPD: only a non-finite J gets here
            y = np.full(6, np.nan)
        # z = W - y, W = [S e_p + D (v_d - v); K_r e_R - D_r w] (6,), in scalars (fewer calls)
        v0, v1, v2, w0, w1, w2 = xd.tolist()
        e0, e1, e2 = e_p.tolist()
        d0, d1, d2 = v_d.tolist()
        r0, r1, r2 = e_R.tolist()
        y0, y1, y2, y3, y4, y5 = y.tolist()
        S, D, K_r, D_r = self.S, self.D, self.K_r, self.D_r
        if self.orientation_lower:
            # N_p^T Jw^T m = Jw^T m - Jv^T y_p, y_p = (Jv Jv^T + lambda^2 I)^-1 Jv Jw^T m (3,)
            m = np.array((K_r * r0 - D_r * w0, K_r * r1 - D_r * w1, K_r * r2 - D_r * w2))  # (3,)
            Jv = J[:3]  # (3, nv)
            A3 = Jv @ Jv.T + self._lam2I3  # (3, 3) SPD
            _c, yp, info3 = self._dposv(A3, Jv @ (J[3:].T @ m), overwrite_a=1, overwrite_b=1)
            if info3 != 0:
                yp = np.full(3, np.nan)
            p0, p1, p2 = yp.tolist()
            y0, y1, y2 = y0 + p0, y1 + p1, y2 + p2
        z = np.array(
            (
                S * e0 + D * (d0 - v0) - y0,
                S * e1 + D * (d1 - v1) - y1,
                S * e2 + D * (d2 - v2) - y2,
                K_r * r0 - D_r * w0 - y3,
                K_r * r1 - D_r * w1 - y4,
                K_r * r2 - D_r * w2 - y5,
            )
        )  # (6,)
        self._p_d, self._err = p_d, e_p
        g = self._g if self._B is None else self._g + self._B * qd  # (nv,)
        return g + J.T @ z + tau0

    def telemetry(self) -> Mapping[str, Any]:
        """``ref``: {frame: (p_ref (3,), R_ref (3, 3))}; ``error`` (3,) [m] of the last step."""
        return {"ref": {self.frame: (self._p_d, self._R_d)}, "error": self._err}
