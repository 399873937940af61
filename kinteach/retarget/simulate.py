"""Marker control: virtual springs from markers to robot points on the floating-base model.

[Lee2011] Sec. III: "connect virtual springs between the marker positions on a human and
corresponding points on the robot ... let them act on a simplified simulation of the robot
upper body dynamics including a free floating base link". Each spring i pulls robot point
p_i(q) (the mapping's point on its link) towards marker m_i(t):

    F_i = K_i (m_i - p_i) + D_i (mdot_i - J_i qdot)                  (N, world frame)
    tau = sum_i J_i^T F_i + k_p (q_home - q) - k_b log(R_base)

(posture k_p on the joints; k_b keeps the base upright and facing +x, so the base translates
freely but the torso, not the base, takes the performer's turns and leans)

with J_i = dp_i/dq (3, nv) over the free base and the joints. The model ([retarget.model])
integrates M qdd = tau - d_j qdot (joint damping implicit, gravity off) at steps of at most
``dt_max``, split evenly inside each marker interval so the output is sampled exactly at the
marker times. Markers are interpolated linearly between samples, their velocities are central
differences interpolated the same way. Before ``t[0]`` the springs hold the first sample for
``settle`` s (the robot starts at home with its base moved so the K-weighted mean spring
displacement is zero), so the output starts settled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from kinteach.errors import DivergenceError
from kinteach.retarget.mapping import MarkerMapping
from kinteach.retarget.markers import MarkerTrajectory

if TYPE_CHECKING:
    from kinteach.retarget.model import FloatingModel
    from kinteach.robot import Robot

DT_MAX = 1e-3  # s, largest integration step
SETTLE_S = 1.0  # s, springs hold the first sample before t[0]
MAX_SPEED = 50.0  # rad/s or m/s on any DoF: beyond it the simulation has diverged


@dataclass(frozen=True)
class Retargeted:
    """The result of marker control, sampled at the marker times.

    Attributes:
        t: (T,) s, the marker file's times.
        joint_names: the robot's joints (kinteach order).
        q: (T, nq) joint angles, rad.       qd: (T, nq) joint velocities, rad/s.
        base_pos: (T, 3) floating base position, m, marker world.
        base_quat: (T, 4) floating base orientation, w x y z.
        markers: names of the springs' markers (mapping order).
        marker_pos: (T, M, 3) marker positions, m.  point_pos: (T, M, 3) the robot points, m.
        mapping: the mapping used.
    """

    t: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    markers: tuple[str, ...]
    marker_pos: np.ndarray
    point_pos: np.ndarray
    mapping: MarkerMapping

    @property
    def errors(self) -> np.ndarray:
        """(T, M) |marker - robot point|, m."""
        return np.linalg.norm(self.marker_pos - self.point_pos, axis=-1)


class MarkerSprings:
    """The spring law above on one FloatingModel (a callable per step; holds its buffers)."""

    def __init__(self, fm: FloatingModel, mapping: MarkerMapping, q_home: np.ndarray) -> None:
        self.fm = fm
        self.sites = np.array([fm.marker_site[s.marker] for s in mapping.springs], dtype=int)
        self.K = np.array([s.stiffness for s in mapping.springs])[:, None]  # (M, 1) N/m
        self.D = np.array([s.damping for s in mapping.springs])[:, None]  # (M, 1) N s/m
        self.k_p = mapping.posture_stiffness  # N m/rad
        self.q_home = np.asarray(q_home, dtype=float)  # (nq,)
        self.k_b = mapping.base_rotation_stiffness  # N m/rad
        self.J = np.zeros((len(self.sites), 3, fm.model.nv))  # (M, 3, nv)
        self._r = np.zeros(3)

    def generalized_force(self, data, m: np.ndarray, mdot: np.ndarray) -> np.ndarray:
        """tau (nv,) for markers m, mdot (M, 3) at the state in ``data``
        (``mj_fwdPosition`` current, as after ``mj_step1``)."""
        import mujoco

        model = self.fm.model
        for k, sid in enumerate(self.sites):
            mujoco.mj_jacSite(model, data, self.J[k], None, int(sid))
        p = data.site_xpos[self.sites]  # (M, 3)
        pdot = self.J @ data.qvel  # (M, 3)
        F = self.K * (m - p) + self.D * (mdot - pdot)  # (M, 3)
        tau = np.einsum("kin,ki->n", self.J, F)  # (nv,)
        tau[self.fm.dof_index] += self.k_p * (self.q_home - data.qpos[self.fm.qpos_index])
        mujoco.mju_quat2Vel(self._r, data.qpos[3:7], 1.0)  # log(R_base) (3,), body = world axis
        tau[3:6] -= self.k_b * self._r
        return tau

    def step(self, data, m: np.ndarray, mdot: np.ndarray) -> None:
        """One integration step of the model under the springs."""
        import mujoco

        mujoco.mj_step1(self.fm.model, data)
        data.qfrc_applied[:] = self.generalized_force(data, m, mdot)
        mujoco.mj_step2(self.fm.model, data)


def initial_base(fm: FloatingModel, data, springs: MarkerSprings, m0: np.ndarray) -> np.ndarray:
    """Base position (3,) that zeroes the K-weighted mean spring displacement at home."""
    p = data.site_xpos[springs.sites]  # (M, 3)
    w = springs.K[:, 0] / springs.K.sum()  # (M,)
    return data.qpos[:3] + w @ (m0 - p)


def retarget(
    robot: Robot,
    markers: MarkerTrajectory,
    mapping: MarkerMapping,
    *,
    dt_max: float = DT_MAX,
    settle: float = SETTLE_S,
) -> Retargeted:
    """Run marker control over ``markers`` (see the module docstring).

    Args:
        robot: the robot whose upper body follows the markers.
        markers: must hold every marker ``mapping`` names (InputError otherwise).
        mapping: springs and damping.
        dt_max: largest integration step, s.  settle: hold time before t[0], s.

    Raises DivergenceError if the simulation blows up (non-finite state or a DoF faster than
    ``MAX_SPEED``).
    """
    import mujoco

    from kinteach.retarget.model import build_floating_model

    traj = markers.select(mapping.markers)
    fm = build_floating_model(
        robot,
        {s.marker: (s.link, s.offset) for s in mapping.springs},
        mapping.joint_damping,
        dt_max,
    )
    data = mujoco.MjData(fm.model)
    springs = MarkerSprings(fm, mapping, robot.home)
    t, P = traj.t, traj.positions  # (T,), (T, M, 3)
    V = np.gradient(P, t, axis=0)  # (T, M, 3) m/s
    fm.set_joints(data, robot.home, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    base0 = initial_base(fm, data, springs, P[0])
    fm.set_joints(data, robot.home, base0, np.array([1.0, 0.0, 0.0, 0.0]))

    n_settle = math.ceil(settle / dt_max) if settle > 0 else 0
    if n_settle:
        fm.model.opt.timestep = settle / n_settle
        zero = np.zeros_like(P[0])
        for _ in range(n_settle):
            springs.step(data, P[0], zero)
        data.qvel[:] = 0.0  # start the recording at rest, as the markers are
    T = t.size
    out_q, out_qd = np.empty((T, len(fm.joint_names))), np.empty((T, len(fm.joint_names)))
    out_bp, out_bq = np.empty((T, 3)), np.empty((T, 4))
    out_p = np.empty_like(P)

    def record(k: int) -> None:
        mujoco.mj_kinematics(fm.model, data)
        out_q[k] = data.qpos[fm.qpos_index]
        out_qd[k] = data.qvel[fm.dof_index]
        out_bp[k], out_bq[k] = data.qpos[:3], data.qpos[3:7]
        out_p[k] = data.site_xpos[springs.sites]

    record(0)
    for k in range(1, T):
        h = t[k] - t[k - 1]
        n = math.ceil(h / dt_max - 1e-9)
        fm.model.opt.timestep = h / n
        for s in range(n):
            a = s / n
            m = (1 - a) * P[k - 1] + a * P[k]
            mdot = (1 - a) * V[k - 1] + a * V[k]
            springs.step(data, m, mdot)
        if not (np.all(np.isfinite(data.qvel)) and np.max(np.abs(data.qvel)) < MAX_SPEED):
            raise DivergenceError(
                f"marker control diverged at t = {t[k]:.3f} s (lower the stiffness or dt_max)"
            )
        record(k)
    return Retargeted(
        t=t.copy(),
        joint_names=fm.joint_names,
        q=out_q,
        qd=out_qd,
        base_pos=out_bp,
        base_quat=out_bq,
        markers=traj.names,
        marker_pos=P.copy(),
        point_pos=out_p,
        mapping=mapping,
    )
