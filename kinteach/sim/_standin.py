"""STAND-IN controllers used until kinteach.control.{position,impedance} land (to be removed).

Minimal versions of the baselines of DESIGN.md 4.6, honouring kinteach.control.interface.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class StandinPositionController:
    """STAND-IN joint PD + gravity on q_d(t) from differential IK of the reference."""

    name = "position"

    def __init__(self, ctx: Any, refs: Any) -> None:
        from kinteach.control.ik import track_joint_trajectory
        from kinteach.control.interface import default_joint_gains
        from kinteach.control.reference import JointReference

        self.ctx = ctx
        P = refs.reference.table[0]  # (K+1, 3)
        Q = track_joint_trajectory(ctx.model, refs.fid, P, refs.R0, refs.q0, ctx.dt)
        self.ref = JointReference(np.arange(Q.shape[0]) * ctx.dt, Q, dt=ctx.dt)
        gains = getattr(ctx.robot, "gains", {}) or {}
        if "joint_kp" in gains:
            self.Kp = np.asarray(gains["joint_kp"], float)
            self.Kd = np.asarray(gains["joint_kd"], float)
        else:
            self.Kp, self.Kd = default_joint_gains(ctx.robot, ctx.model.nv)
        self._tel: dict = {}

    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        pass

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        q_d, qd_d, _ = self.ref.at(t)
        return self.ctx.data.g + self.Kp * (q_d - q) + self.Kd * (qd_d - qd)

    def telemetry(self) -> dict:
        return self._tel


class StandinImpedanceController:
    """STAND-IN Cartesian impedance: S = 200 I, D = 2 d sqrt(S) I, orientation held."""

    name = "impedance"

    def __init__(
        self,
        ctx: Any,
        refs: Any,
        stiffness: float | None = None,
        damping_ratio: float | None = None,
    ) -> None:
        import pinocchio as pin

        self.pin = pin
        self.ctx = ctx
        self.refs = refs
        gains = getattr(ctx.robot, "gains", {}) or {}
        S = float(stiffness if stiffness is not None else gains.get("cartesian_stiffness", 200.0))
        d = float(
            damping_ratio
            if damping_ratio is not None
            else gains.get("cartesian_damping_ratio", 0.7)
        )
        self.S = S
        self.D = 2.0 * d * math.sqrt(S)
        self.Sr = 20.0  # Nm/rad
        self.Dr = 2.0 * 0.7 * math.sqrt(self.Sr * 0.05)
        self.Dn = 1.0  # null-space joint damping, Nm s/rad
        self.P, self.V, _ = refs.reference.table
        self.kend = self.P.shape[0] - 1
        self._tel: dict = {}

    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        pass

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        pin = self.pin
        m, dat = self.ctx.model, self.ctx.data
        k = min(int(round(t / self.ctx.dt)), self.kend)
        J = pin.getFrameJacobian(m, dat, self.refs.fid, pin.LOCAL_WORLD_ALIGNED)  # (6, nv)
        M = dat.oMf[self.refs.fid]
        v = J @ qd  # (6,)
        e_p = self.P[k] - M.translation  # (3,)
        v_d = self.V[k] if k < self.kend else 0.0
        e_R = pin.log3(self.refs.R0 @ M.rotation.T)  # (3,)
        F = np.concatenate([self.S * e_p + self.D * (v_d - v[:3]), self.Sr * e_R - self.Dr * v[3:]])
        return dat.g + J.T @ F - self.Dn * qd

    def telemetry(self) -> dict:
        return self._tel


class _Traj:
    def __init__(self, t: np.ndarray, mean: np.ndarray) -> None:
        self.t = t
        self.mean = mean


def standin_generate(model: Any, dt: float | None = None) -> _Traj:
    """STAND-IN GMR over time (Gaussian responsibilities, no forward-backward)."""
    mu, Sigma = model.state_gaussians()  # (N, 1+D), (N, 1+D, 1+D)
    dt = model.dt if dt is None else dt
    T = float(mu[-1, 0] + 2.0 * math.sqrt(Sigma[-1, 0, 0]))
    t = np.arange(0.0, T + 0.5 * dt, dt)  # (T,)
    ttS = Sigma[:, 0, 0]  # (N,)
    logh = -0.5 * (t[:, None] - mu[None, :, 0]) ** 2 / ttS - 0.5 * np.log(ttS)  # (T, N)
    h = np.exp(logh - logh.max(axis=1, keepdims=True))
    h /= h.sum(axis=1, keepdims=True)
    slope = Sigma[:, 1:, 0] / ttS[:, None]  # (N, D)
    mean = np.einsum(
        "tn,tnd->td", h, mu[None, :, 1:] + slope[None] * (t[:, None, None] - mu[None, :, 0:1])
    )
    return _Traj(t, mean)
