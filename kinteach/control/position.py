"""Stiff joint position control + gravity: the tracking baseline and TTC's joint servo.

``tau = g(q) + Kp (q_d - q) + Kd (qd_d - qd) [+ M(q) qdd_d]`` ([Saveriano2015] V, Fig. 6:
"tracks well, makes teaching impossible"). Gains default to the robot's ``[gains] joint_kp`` /
``joint_kd`` (see ``default_joint_gains``). The simulated LWR tracks TTC's integrated ``q_d``
with this same law, as the real one does through FRI (docs/design.md 4.4): ``JointVelocityServo``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from kinteach.control.ik import track_joint_trajectory
from kinteach.control.interface import ControllerContext, MassMatrixView, default_joint_gains
from kinteach.control.reference import CartesianReference, JointReference
from kinteach.errors import InputError


def _gains(ctx: ControllerContext, kp, kd, q0: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    nv = ctx.model.nv
    if kp is not None and kd is not None:
        return (
            np.broadcast_to(np.asarray(kp, dtype=float), (nv,)).copy(),
            np.broadcast_to(np.asarray(kd, dtype=float), (nv,)).copy(),
        )
    M = None
    if q0 is not None:
        import pinocchio as pin

        M = pin.crba(ctx.model, ctx.model.createData(), np.asarray(q0, dtype=float))
    if ctx.robot is None and M is None:
        M = np.eye(nv) * 0.5
    return default_joint_gains(ctx.robot, M, ctx.dt)


class JointPositionController:
    """Track a joint reference ``q_d(t)`` with stiff PD + gravity (+ ``M qdd_d`` feedforward).

    ``kp`` [Nm/rad], ``kd`` [Nm s/rad]: scalars or (nv,), default ``default_joint_gains``.
    ``cartesian``: ``(frame name, frame id, CartesianReference, R_ref)`` when the joint reference
    came from a Cartesian primitive (``from_cartesian``), so ``telemetry`` can report the
    frame's reference pose.
    """

    name = "position"

    def __init__(
        self,
        ctx: ControllerContext,
        reference: JointReference,
        *,
        kp=None,
        kd=None,
        feedforward: bool = True,
        cartesian: tuple[str, int, CartesianReference, np.ndarray | None] | None = None,
    ) -> None:
        self.ctx = ctx
        self.reference = reference
        self.Kp, self.Kd = _gains(ctx, kp, kd, reference.at(reference.t_start)[0])
        self.feedforward = feedforward
        self._cart = cartesian
        self._sym = MassMatrixView(ctx.model.nv)
        self._t = 0.0
        self._q_d = reference.at(reference.t_start)[0]

    @classmethod
    def from_cartesian(
        cls,
        ctx: ControllerContext,
        frame: str,
        frame_id: int,
        reference: CartesianReference,
        q0: np.ndarray,
        *,
        hold_orientation: bool = True,
        **kwargs: Any,
    ) -> JointPositionController:
        """Joint reference by differential IK (``track_joint_trajectory``) of the frame's
        Cartesian reference from ``q0`` (the run's start configuration), orientation held at
        its value at ``q0`` ([Saveriano2015] IV: EE orientation constant) unless
        ``hold_orientation=False``; posture pulled toward ``q0``."""
        Q, R_ref = joint_path_from_cartesian(ctx, frame_id, reference, q0, hold_orientation)
        joint_ref = JointReference(reference.grid(), Q, dt=ctx.dt)
        return cls(ctx, joint_ref, cartesian=(frame, frame_id, reference, R_ref), **kwargs)

    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        self._t = t0

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``g + Kp (q_d - q) + Kd (qd_d - qd) + M qdd_d`` (nv,) [Nm]."""
        self._t = t
        q_d, qd_d, qdd_d = self.reference.at(t)  # (nv,) each
        self._q_d = q_d
        data = self.ctx.data
        tau = data.g + self.Kp * (q_d - q) + self.Kd * (qd_d - qd)
        if self.feedforward:
            tau += self._sym(data.M) @ qdd_d
        return tau

    def telemetry(self) -> Mapping[str, Any]:
        """``q_ref`` (nv,) and, for a Cartesian reference, ``ref``: {frame: (p_ref, R_ref)}."""
        out: dict[str, Any] = {"q_ref": self._q_d}
        if self._cart is not None:
            frame, _fid, ref, R_ref = self._cart
            out["ref"] = {frame: (ref.at(self._t)[0], R_ref)}
        return out


def joint_path_from_cartesian(
    ctx: ControllerContext,
    frame_id: int,
    reference: CartesianReference,
    q0: np.ndarray,
    hold_orientation: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """``(Q (K+1, nq) on the reference's control grid, R_ref (3, 3) or None)`` by differential
    IK from ``q0``; the orientation held is the frame's at ``q0``."""
    import pinocchio as pin

    model = ctx.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q0, dtype=float))
    R_ref = data.oMf[frame_id].rotation.copy() if hold_orientation else None
    robot = ctx.robot
    q_min = None if robot is None else robot.q_min
    q_max = None if robot is None else robot.q_max
    P = reference.table[0]  # (K+1, 3)
    try:
        Q = track_joint_trajectory(model, frame_id, P, R_ref, q0, ctx.dt, q_min=q_min, q_max=q_max)
    except InputError:
        if R_ref is None:
            raise
        # the position with the orientation held is out of reach (a 6-DoF arm, or fewer):
        # position first, the orientation as a lower-priority task
        try:
            Q = track_joint_trajectory(
                model, frame_id, P, None, q0, ctx.dt, q_min=q_min, q_max=q_max, R_secondary=R_ref
            )
        except InputError:
            # the orientation's steps, clipped at joint limits, left the position behind (a
            # path that turns the frame far from R_ref): the position alone, as the start IK
            Q = track_joint_trajectory(
                model, frame_id, P, None, q0, ctx.dt, q_min=q_min, q_max=q_max
            )
    return Q, R_ref


class JointVelocityServo:
    """TTC's joint servo: integrate a commanded ``qdot`` into ``q_d`` and track it stiffly.

    Each ``step``: ``tau = g + Kp (q_d - q) + Kd (qdot - qd)``, then ``q_d <- clip(q_d + qdot dt,
    q_min, q_max)``. ``command(qdot)`` (nv,) [rad/s] sets the velocity used from the next step
    (TTC calls it before ``step``). ``reset`` puts ``q_d = q0`` and ``qdot = 0``.
    """

    name = "joint_velocity_servo"
    step: Callable[[float, np.ndarray, np.ndarray], np.ndarray]
    """``step(t, q, qd)``: the torque (nv,) [Nm] of the class docstring's law, ``q_d`` advanced;
    the C kernel's form or the numpy one, bound at construction."""

    def __init__(self, ctx: ControllerContext, *, kp=None, kd=None, q0=None) -> None:
        self.ctx = ctx
        nv = ctx.model.nv
        robot = ctx.robot
        q_ref = q0 if q0 is not None else (None if robot is None else robot.home)
        self.Kp, self.Kd = _gains(ctx, kp, kd, q_ref)
        self.q_min = ctx.model.lowerPositionLimit if robot is None else robot.q_min
        self.q_max = ctx.model.upperPositionLimit if robot is None else robot.q_max
        self._q_d = np.zeros(nv) if q_ref is None else np.array(q_ref, dtype=float)
        self._q_used = self._q_d
        self._qdot = np.zeros(nv)
        from kinteach import native

        k = native.kernels()
        ok = all(np.asarray(a).dtype == np.float64 and np.shape(a) == (nv,)
                 for a in (self.Kp, self.Kd, self.q_min, self.q_max))  # fmt: skip
        self._kernel = k.servo_step if k is not None and ok else None
        # the law's form, chosen once: C (kinteach.native.servo_step) or numpy (the reference)
        self.step = self._step_numpy if self._kernel is None else self._step_kernel

    @property
    def q_d(self) -> np.ndarray:
        """The integrated joint reference (nv,) [rad] used by the next ``step``."""
        return self._q_d

    def command(self, qdot: np.ndarray) -> None:
        """Commanded joint velocity (nv,) [rad/s]."""
        self._qdot = np.asarray(qdot, dtype=float)

    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        self._q_d = np.array(q0, dtype=float)
        self._q_used = self._q_d
        self._qdot = np.zeros_like(self._q_d)

    def advance(self, qdot: np.ndarray, q_d_next: np.ndarray) -> None:
        """The state after a step whose torque was computed elsewhere with this servo's law
        (``kinteach.native``'s ``TTCCore``): ``qdot`` (nv,) [rad/s] was commanded and
        ``q_d_next`` (nv,) [rad] is the integrated, clipped reference."""
        self._qdot = qdot
        self._q_used, self._q_d = self._q_d, q_d_next

    @property
    def uses_kernel(self) -> bool:
        """Whether ``step`` is the C kernel's (bound at construction)."""
        return self._kernel is not None

    def _step_kernel(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``step`` by ``kinteach.native.servo_step``: the two lines of ``_step_numpy`` in C."""
        kernel = self._kernel
        assert kernel is not None  # bound only when the kernels are built
        tau, q_next = np.empty(q.shape[0]), np.empty(q.shape[0])
        kernel(self.ctx.data.g, self.Kp, self.Kd, self._q_d, self._qdot, q, qd,
               self.ctx.dt, self.q_min, self.q_max, tau, q_next)  # fmt: skip
        self._q_used, self._q_d = self._q_d, q_next
        return tau

    def _step_numpy(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``g + Kp (q_d - q) + Kd (qdot - qd)`` (nv,) [Nm], then ``q_d`` integrated and
        clipped (the reference form)."""
        tau = self.ctx.data.g + self.Kp * (self._q_d - q) + self.Kd * (self._qdot - qd)
        self._q_used = self._q_d
        self._q_d = np.clip(self._q_d + self._qdot * self.ctx.dt, self.q_min, self.q_max)
        return tau

    def telemetry(self) -> Mapping[str, Any]:
        return {"q_ref": self._q_used, "qdot_cmd": self._qdot}
