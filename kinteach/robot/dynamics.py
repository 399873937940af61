"""Exact joint-space dynamics for robots with ``<mimic>`` (passive, coupled) joints.

Pinocchio 4.1 builds URDF mimic joints with no coordinates of their own (nq = nv = actuated
joints) and gets forward kinematics, frame Jacobians, ``rnea``, ``nonLinearEffects`` and
``computeGeneralizedGravity`` right on them, but not the rest (measured on justin19):
``crba`` returns wrong cross terms between a mimicked joint and the joints beyond the mimic
(up to 15 kg m^2), ``computeCoriolisMatrix`` never returns once nv >= 17, and ``computeAllTerms``,
``aba``, ``computeMinverse`` and the RNEA derivatives refuse mimic joints.

``CoupledDynamics`` computes M, g, nle and C on the *expanded* model (every moving joint its own
coordinate, no mimic) and reduces them with the constant coupling matrix G:

    q_full = G q + b,   qd_full = G qd                       G (nv_full, nq), b (nq_full,)
    M = G^T M_full G,   g = G^T g_full,   C = G^T C_full G,  nle = G^T nle_full

(the Lagrangian of the coupled system; with G constant, dM/dt - 2 C stays skew-symmetric).
For a robot without mimic joints G = I and it calls Pinocchio directly. The per-step
:meth:`CoupledDynamics.compute_all_terms` takes g and nle from the mimic model itself (right
there, and equal to the reductions to ~1e-15) and only M from the expanded model.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from kinteach.errors import InputError

if TYPE_CHECKING:
    import pinocchio as pin

    from kinteach.robot.robot import Robot


@dataclass(frozen=True)
class CoupledDynamics:
    """Dynamics of ``robot`` in its actuated coordinates (q (nq,) rad, qd (nq,) rad/s).

    Attributes:
        model, data: the expanded Pinocchio model (mimic joints as ordinary joints, their
            armature and damping 0) and its data; the robot's own model if it has no mimic.
        G: (nv_full, nq) coupling, qd_full = G qd.   b: (nq_full,) offsets, q_full = G q + b.
        coupled: True if the robot has mimic joints.
    """

    model: pin.Model
    data: pin.Data
    G: np.ndarray
    b: np.ndarray
    coupled: bool

    def full(self, q: np.ndarray, qd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(q_full, qd_full) of the expanded model."""
        v = np.zeros(self.G.shape[1]) if qd is None else np.asarray(qd, float)
        return self.G @ np.asarray(q, float) + self.b, self.G @ v

    @cached_property
    def _mirror(self) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices below the diagonal of (nv_full, nv_full) and of their mirror images."""
        n = self.G.shape[0]
        il = np.tril_indices(n, -1)
        return np.ravel_multi_index(il, (n, n)), np.ravel_multi_index((il[1], il[0]), (n, n))

    def _reduce_mass(self, Mf_upper: np.ndarray) -> np.ndarray:
        """``G^T M_full G`` (nq, nq) from a full-model mass matrix whose upper triangle holds."""
        Mf = Mf_upper.copy()  # (nv_full, nv_full)
        flat = Mf.ravel()
        lower, upper = self._mirror
        flat[lower] = flat[upper]  # both triangles (Pinocchio fills the upper one)
        return self.G.T @ Mf @ self.G

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) (nq, nq), kg m^2, symmetric (both triangles), armature included."""
        import pinocchio as pin

        qf, _ = self.full(q)
        return self._reduce_mass(pin.crba(self.model, self.data, qf))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q) (nq,), N m."""
        import pinocchio as pin

        qf, _ = self.full(q)
        return self.G.T @ pin.computeGeneralizedGravity(self.model, self.data, qf)

    def nonlinear_effects(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + g(q) (nq,), N m."""
        import pinocchio as pin

        qf, vf = self.full(q, qd)
        return self.G.T @ pin.nonLinearEffects(self.model, self.data, qf, vf)

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, qd) (nq, nq), N m s (Pinocchio's, so dM/dt - 2 C is skew)."""
        import pinocchio as pin

        qf, vf = self.full(q, qd)
        return self.G.T @ pin.computeCoriolisMatrix(self.model, self.data, qf, vf) @ self.G

    @cached_property
    def _scratch(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
        """Per-step work arrays of :meth:`compute_all_terms`: ``G`` and ``G^T`` C-contiguous,
        ``q_full`` (nq_full,), ``G^T M_full`` (nq, nv_full), and whether ``b`` is nonzero."""
        G = np.ascontiguousarray(self.G)  # (nv_full, nq)
        n_full, n = G.shape
        return (
            G,
            np.ascontiguousarray(G.T),
            np.empty(n_full),
            np.empty((n, n_full)),
            bool(np.any(self.b)),
        )

    @cached_property
    def _mirror_f(self) -> tuple[np.ndarray, np.ndarray]:
        """``_mirror`` for a Fortran-ordered (nv_full, nv_full) matrix read through its
        C-ordered transpose (``M.T.reshape(-1)``, a view): element (i, j) sits at i + j n."""
        n = self.G.shape[0]
        il = np.tril_indices(n, -1)  # (i > j): below the diagonal
        return il[0] + il[1] * n, il[1] + il[0] * n

    def compute_all_terms(
        self, model: pin.Model, data: pin.Data, q: np.ndarray, qd: np.ndarray
    ) -> None:
        """``pin.computeAllTerms(model, data, q, qd)`` that also works on a mimic model.

        ``model, data``: the robot's own model (``Robot.pinocchio()``). Fills joint placements
        and velocities, joint Jacobians (``data.J``; on a mimic model it has Pinocchio's
        extended width, read it with ``pin.getFrameJacobian``), ``data.M`` (both triangles),
        ``data.nle`` and ``data.g``. Frames need ``pin.updateFramePlacements`` after, as usual.

        On a mimic model, the fewest recursions that are exact there (module docstring):
        ``computeGeneralizedGravity`` (g), ``nonLinearEffects`` (nle; also the joint
        velocities ``data.v``), ``computeJointJacobians`` (``data.oMi`` and ``data.J``) on the
        robot's model, and one ``crba`` on the expanded model reduced as ``G^T M_full G`` (its
        upper triangle mirrored in place, two matrix products into ``data.M``). Cost on
        justin19: ~15 us (was ~23 us with ``computeAllTerms`` on the expanded model, its
        reductions and a separate ``forwardKinematics``; ~75 us for separate crba, nle and
        gravity calls with copies).
        """
        import pinocchio as pin

        if not self.coupled:
            pin.computeAllTerms(model, data, q, qd)
            return
        G, GT, qf, GTM, has_b = self._scratch
        pin.computeGeneralizedGravity(model, data, q)  # data.g (exact on mimic models)
        pin.nonLinearEffects(model, data, q, qd)  # data.nle, data.v
        pin.computeJointJacobians(model, data, q)  # data.oMi, data.J
        np.dot(G, q, out=qf)  # q_full = G q + b
        if has_b:
            qf += self.b
        pin.crba(self.model, self.data, qf)
        Mf = self.data.M  # (nv_full, nv_full) view, Fortran order, upper triangle valid
        flat = Mf.T.reshape(-1)  # a view: element (i, j) at i + j n
        lower, upper = self._mirror_f
        flat[lower] = flat[upper]
        np.matmul(GT, Mf, out=GTM)  # (nq, nv_full)
        np.matmul(GTM, G, out=data.M)  # (nq, nq) = G^T M_full G, written into data.M


def coupled_dynamics(robot: Robot) -> CoupledDynamics:
    """The ``CoupledDynamics`` of ``robot`` (a fresh expanded model with its own data)."""
    from kinteach.robot.pinocchio_model import build_pinocchio, set_joint_dynamics

    mimics = {n: j.mimic for n, j in robot.urdf.joints.items() if j.mimic is not None}
    if not mimics:
        model, data = robot.pinocchio()
        n = robot.nq
        return CoupledDynamics(model, data, np.eye(model.nv, n), np.zeros(model.nq), False)
    model = build_pinocchio(robot.urdf, robot.urdf_text, mimic=False)
    set_joint_dynamics(model, robot.joint_names, robot.armature, robot.damping)
    index = {n: i for i, n in enumerate(robot.joint_names)}
    G = np.zeros((model.nv, robot.nq))  # (nv_full, nq)
    b = np.zeros(model.nq)  # (nq_full,)
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if j.nv == 0:
            continue
        if j.nq != 1 or j.nv != 1:
            raise InputError(
                f"joint {model.names[jid]!r}: coupled robots need 1-DoF joints "
                "(revolute or prismatic)",
                path=robot.urdf_path,
            )
        name = model.names[jid]
        if name in mimics:
            m = mimics[name]
            G[j.idx_v, index[m.joint]] = m.multiplier
            b[j.idx_q] = m.offset
        else:
            G[j.idx_v, index[name]] = 1.0
    return CoupledDynamics(model, model.createData(), G, b, True)
