"""The motion refinement tube controller ([Lee2011] V, eqs. 5-10) for ``kinteach run``.

Control law ([Lee2011] eq. 7), with ``e = q - q_d``::

    tau = g(q) + M(q) qdd_d + C(q, qd) qd_d - D(q) (qd - qd_d) - s(q, q_d)

- ``q_d(t)``: the C2 joint reference from the primitive's frames by multi-frame IK
  (:mod:`kinteach.sim.multiframe`), or from a joint-space primitive directly.
- ``M(q) qdd_d + C(q, qd) qd_d`` without the matrices: Pinocchio's Coriolis matrix is the
  Christoffel one, so ``C(q, v) w = Gamma(v, w)`` is a *symmetric* bilinear form whose diagonal
  is ``h(v) = C(q, v) v = nle(q, v) - g(q)``; polarization gives, exactly,
  ``C(q, qd) qd_d = (h(qd + qd_d) - h(qd - qd_d)) / 4``. With ``rnea(q, v, a) = M(q) a + h(v)
  + g(q)`` (armature included) the two evaluations also carry the inertial term::

      M qdd_d + C(q, qd) qd_d = (rnea(q, qd + qd_d, 2 qdd_d) - rnea(q, qd - qd_d, -2 qdd_d)) / 4

  (gravity cancels). Two ``pin.rnea`` calls (correct with mimic joints) replace
  ``computeCoriolisMatrix`` (which hangs on Pinocchio 4.1 mimic models) and both matrix
  products; ``tests/control/test_tube_controller.py`` checks it against
  ``Robot.dynamics().coriolis`` and ``mass_matrix``. ``nle`` at ``qd_d`` alone is not the same
  (docs/design.md 4.6).
- ``M``, ``g``: the loop's ``data.M`` and ``data.g`` (``Robot.dynamics().compute_all_terms`` on
  a robot with mimic joints: Pinocchio's ``crba`` is wrong there).
- ``s = d/dq sum_i V_c,i = J^T w`` (eqs. 9-10) with one stacked Jacobian ``J`` (6m, nv) of the
  m tube frames and the stacked frame wrenches ``w = [f(e_t) n; f(e_r) a]``
  (:mod:`kinteach.control.tube_wrench`, the law of :func:`~kinteach.control.stiffness.
  tube_force`), with ``V_c,i = V_s(e_t,i) + V_s(e_r,i)`` on the distance and the rotation
  angle between frame ``i`` and its desired pose ``p_d,i, R_d,i = FK_i(q_d)`` ([Lee2011] V-A),
  each with ``chi = (k0, kl, Fmax, delta(t))`` (eq. 8; frames and gains:
  :mod:`kinteach.control.tube_options`). The deviations of a step are computed once and
  reused by the statistics (:mod:`kinteach.control.tube_stats`) and the damping.
- ``D``: double diagonalization of ``M`` and ``K = J^T H J`` (Gauss-Newton ``ds/dq``, ``H`` the
  block-diagonal Cartesian Hessian) on the impedance-controlled joints, modal damping ratio
  ``zeta`` (0.7) with the modal-frequency floor ``omega_floor`` (5 rad/s), recomputed every
  ``damping_every`` steps (:data:`DAMPING_EVERY` = 20: 50 Hz). ``M(q)`` and ``K`` change over
  tens of ms (the fastest closed-loop mode is ~100 rad/s, hand orientation), and a held ``D`` is
  still symmetric PSD, so the law stays passive between updates (docs/design.md 4.6).
- Joints that move no tube frame (on justin19: the neck, [Lee2011] VI "a standard position
  controller for the neck") are under joint PD instead of ``-D e_dot - s``:
  ``Kp (q_d - q) + Kd (qd_d - qd)`` with the robot's joint gains (their Jacobian columns are
  zero, so ``s`` and ``K`` vanish there by construction).

Where the reference is at rest (every ``|qd_d|`` below :data:`STILL_QD`, every ``|qdd_d|``
below :data:`STILL_QDD`: holds, a primitive's end) ``C qd_d`` and ``M qdd_d`` are skipped
(they are below 1e-7 Nm there); with ``qd_d`` at rest and ``qdd_d`` not, ``M qdd_d`` is a
matrix product.

The feedback ``s + D (qd - qd_d) + Kp (q - q_d)`` is one product ``B^T x`` with
``B = [J; D_full; diag(Kp)]`` and ``x = [w; qd - qd_d; q - q_d]`` held in preallocated arrays
(the Jacobians are written into ``B``'s top rows); the frames' placements are read through
views of ``data.oMf``. What a step costs: ``benchmarks/tube_loop.py`` and docs/design.md 4.6.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from kinteach.control.damping import DEFAULT_OMEGA_FLOOR, DEFAULT_ZETA
from kinteach.control.damping import double_diagonalization_damping as _dd
from kinteach.control.interface import ControllerContext, MassMatrixView, default_joint_gains
from kinteach.control.stiffness import FrameError, TubeStiffness
from kinteach.control.tube_options import (
    FRAME_KEYS,
    TOP_KEYS,
    TubeFrameSpec,
    default_gains,
    load_tube_config,
    nonnegative_float,
    parse_radius_overrides,
    radius_table,
    resolve_frames,
    robot_tube,
    tube_epsilons,
    validate_options,
    with_config,
)
from kinteach.control.tube_stats import INSIDE_SLACK, NO_WALL_M, TubeStatistics, telemetry
from kinteach.control.tube_wrench import (
    FrameDeviation,
    ResolvedFrame,
    TubeFrame,
    bind_frame_errors,
    frames_on_grid,
    hessian_entries,
    hessian_index,
)
from kinteach.errors import InputError

__all__ = [
    "DAMPING_EVERY",
    "FRAME_KEYS",
    "INSIDE_SLACK",
    "NO_WALL_M",
    "STATS_EVERY",
    "STILL_QD",
    "STILL_QDD",
    "TOP_KEYS",
    "FrameDeviation",
    "ResolvedFrame",
    "TubeController",
    "TubeFrame",
    "TubeFrameSpec",
    "build",
    "default_gains",
    "load_tube_config",
    "parse_radius_overrides",
    "resolve_frames",
    "tube_epsilons",
    "validate_options",
    "with_config",
]

STATS_EVERY = 10  # steps between two tube statistics samples (10 ms at 1 kHz)
DAMPING_EVERY = 20  # steps between two double diagonalizations (50 Hz; module docstring)
STILL_QD = 1e-9  # rad/s: below it on every joint, qd_d counts as 0 (|C qd_d| < 1e-7 Nm)
STILL_QDD = 1e-9  # rad/s^2: below it on every joint, qdd_d counts as 0 (|M qdd_d| < 1e-7 Nm)


class TubeController:
    """[Lee2011] eq. 7 on justin19 (or any robot); see the module docstring.

    Args:
        ctx: the controller context (model, fresh data, robot, dt).
        joint_ref: ``JointReference`` q_d on the control grid.
        frames: a :class:`~kinteach.control.tube_wrench.ResolvedFrame` per tube frame (spec,
            frame id, radii (K+1,) already resolved: primitive, eps or override, m / rad).
        position_joints: indices of the joints under joint PD (the neck); they must move no
            tube frame (their Jacobian columns are then zero, so ``s`` and ``K`` vanish there).
        zeta, omega_floor: damping ratio and modal-frequency floor [rad/s] of the damping.
        damping_every: steps between two recomputations of D.
        references: ``{frame: (p_ref (K+1, 3) | None, R_ref (K+1, 3, 3) | None)}`` for the log.
    """

    name = "tube"
    needs_contact = False

    def __init__(
        self,
        ctx: ControllerContext,
        joint_ref: Any,
        frames: Sequence[ResolvedFrame],
        *,
        position_joints: tuple[int, ...] = (),
        zeta: float = DEFAULT_ZETA,
        omega_floor: float = DEFAULT_OMEGA_FLOOR,
        damping_every: int = DAMPING_EVERY,
        references: Mapping[str, tuple[Any, Any]] | None = None,
    ) -> None:
        import pinocchio as pin

        if not frames:
            raise InputError("the tube controller needs at least one tube frame")
        if not (isinstance(damping_every, int) and damping_every >= 1):
            raise InputError(f"damping_every must be an integer >= 1, got {damping_every!r}")
        for what, v in (("zeta", zeta), ("omega_floor", omega_floor)):
            if not (math.isfinite(v) and v >= 0.0) or (what == "zeta" and v == 0.0):
                raise InputError(f"tube controller {what} = {v!r} out of range")
        for rf in frames:  # k0, kl, Fmax > 0 (InputError naming the field)
            for gains in (rf.spec.translation, rf.spec.rotation):
                if gains is not None:
                    TubeStiffness(*gains, 0.0)
        model = ctx.model
        self.ctx = ctx
        self.ref = joint_ref
        self.Pq, self.Vq, self.Aq = joint_ref.table  # (K+1, nv) each
        self.K_end = self.Pq.shape[0] - 1
        self.zeta, self.omega_floor, self.damping_every = zeta, omega_floor, damping_every
        # reference samples at rest: M qdd_d and C qd_d are skipped there (module docstring)
        self._moving_v = (np.abs(self.Vq).max(axis=1) > STILL_QD).tolist()
        self._moving_a = (np.abs(self.Aq).max(axis=1) > STILL_QDD).tolist()
        nv = model.nv
        self.nv = nv
        self.pos_idx = np.array(sorted(position_joints), dtype=int)
        self.imp_idx = np.array([j for j in range(nv) if j not in set(position_joints)], dtype=int)
        self._sym = MassMatrixView(nv)
        self._cdata = model.createData()  # rnea calls for M qdd_d + C qd_d (not the loop's data)
        Kp, Kd = (
            default_joint_gains(ctx.robot, np.eye(nv) * 0.5)
            if ctx.robot is not None
            else (np.full(nv, 100.0), np.full(nv, 5.0))
        )
        self.Kp, self.Kd = Kp[self.pos_idx], Kd[self.pos_idx]
        self.frames = frames_on_grid(model, ctx.data, self.Pq, frames)
        self.references = dict(references or {})
        # The feedback torque J^T w + D e_dot + Kp e in one product B^T x (step):
        # B = [J (6m, nv); D_full (nv, nv); diag(Kp_full)], x = [w; qd - qd_d; q - q_d].
        m6 = 6 * len(self.frames)
        self._B = np.zeros((m6 + 2 * nv, nv))
        self._J = self._B[:m6]  # stacked frame Jacobians [v; omega] (a view)
        self._D_full = self._B[m6 : m6 + nv]  # D on the impedance joints, Kd on the position ones
        self._D_full[self.pos_idx, self.pos_idx] = self.Kd
        Kp_full = np.zeros(nv)  # joint PD stiffness on the position joints only
        Kp_full[self.pos_idx] = self.Kp
        self._B[m6 + nv :] = np.diag(Kp_full)
        self._x = np.zeros(m6 + 2 * nv)
        self._xw, self._xe, self._xq = self._x[:m6], self._x[m6 : m6 + nv], self._x[m6 + nv :]
        self._D = np.zeros((self.imp_idx.size, self.imp_idx.size))
        self._imp_grid = np.ix_(self.imp_idx, self.imp_idx)
        self._H = np.zeros((m6, m6))  # Cartesian Hessian; only the frames' 3x3 blocks change
        self._H_idx = hessian_index(self.frames)
        self._rnea = pin.rnea
        self._v1, self._v2 = np.empty(nv), np.empty(nv)  # qd +- qd_d
        self._a1, self._a2 = np.empty(nv), np.empty(nv)  # +-2 qdd_d
        self._dt = ctx.dt
        self._k = 0
        self._q_d = self.Pq[0]
        self._last_K: np.ndarray | None = None
        self._stats = TubeStatistics(self.frames)
        self.reset(0.0, self.Pq[0], np.zeros(nv))

    # -- contract -------------------------------------------------------------------------------
    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        """Restart the statistics and bind the frame errors' form (kernel or numpy, see
        :func:`~kinteach.control.tube_wrench.bind_frame_errors`)."""
        self._count = 0
        self._stats.reset()
        self._form = bind_frame_errors(self.frames, self.ctx.model, self.ctx.data, self._J,
                                       self._xw)  # fmt: skip
        self._errors = self._form.errors  # J (6m, nv) into B, w (6m,) into x
        self._deviations = self._form.deviations

    def frame_errors(self, k: int) -> list[FrameError]:
        """The :class:`FrameError` of every tube frame at grid index ``k`` (data must be fresh;
        for checks against :func:`~kinteach.control.stiffness.tube_torque`, not the hot path)."""
        import pinocchio as pin

        model, data = self.ctx.model, self.ctx.data
        out = []
        for fr in self.frames:
            M = data.oMf[fr.fid]
            chi_t = chi_r = None
            if fr.gains_t is not None:
                assert fr.radius_t is not None  # resolved with the gains (build)
                chi_t = TubeStiffness(*fr.gains_t, float(fr.radius_t[k]))
            if fr.gains_r is not None:
                assert fr.radius_r is not None  # resolved with the gains (build)
                chi_r = TubeStiffness(*fr.gains_r, float(fr.radius_r[k]))
            J = pin.getFrameJacobian(model, data, fr.fid, pin.LOCAL_WORLD_ALIGNED)
            out.append(FrameError(J, M.translation, np.array(fr.P_d[k]), M.rotation, fr.R_d[k],
                                  chi_t, chi_r))  # fmt: skip
        return out

    def _hessian(self) -> np.ndarray:
        """Block-diagonal Cartesian Hessian (6m, 6m) of the summed potentials at this step's
        deviations, written into ``self._H`` (its zero blocks stay zero) with one indexed
        assignment."""
        H = self._H
        H.ravel()[self._H_idx] = hessian_entries(self.frames, self._deviations())
        return H

    def _update_damping(self) -> None:
        """``K`` (Gauss-Newton ds/dq) and ``D`` (double diagonalization) on the impedance
        joints at this step's Jacobians and deviations."""
        imp = self.imp_idx
        Ji = self._J[:, imp]  # (6m, n_imp)
        K = Ji.T @ (self._hessian() @ Ji)  # Gauss-Newton ds/dq on the impedance joints
        K = 0.5 * (K + K.T)
        self._last_K = K
        M = self._sym(self.ctx.data.M)[self._imp_grid]  # (n_imp, n_imp)
        self._D = _dd(M, K, zeta=self.zeta, omega_floor=self.omega_floor)
        self._D_full[self._imp_grid] = self._D

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """[Lee2011] eq. 7 torque (nv,) [Nm] at sim time ``t`` [s]."""
        k = int(t / self._dt + 0.5)
        if k > self.K_end:
            k = self.K_end
        self._k = k
        n = self._count
        self._count = n + 1
        q_d, qd_d, qdd_d = self.Pq[k], self.Vq[k], self.Aq[k]  # (nv,) each
        self._q_d = q_d
        self._errors(k)  # J (6m, nv) into B, w (6m,) into x
        np.subtract(qd, qd_d, out=self._xe)
        np.subtract(q, q_d, out=self._xq)
        if n % self.damping_every == 0:
            self._update_damping()
        if n % STATS_EVERY == 0:
            self._stats.sample(self._deviations())
        fb = self._x @ self._B  # (nv,) = J^T w + D (qd - qd_d) + Kp (q - q_d); s = J^T w (eq. 10)
        data = self.ctx.data
        if self._moving_v[k]:
            # g + M qdd_d + C(q, qd) qd_d by polarization of rnea (module docstring)
            v1, v2, a1, a2 = self._v1, self._v2, self._a1, self._a2
            np.add(qd, qd_d, out=v1)
            np.subtract(qd, qd_d, out=v2)
            if self._moving_a[k]:
                np.multiply(qdd_d, 2.0, out=a1)
                np.negative(a1, out=a2)
            else:
                a1.fill(0.0)
                a2.fill(0.0)
            model, cd, rnea = self.ctx.model, self._cdata, self._rnea
            tau = rnea(model, cd, q, v1, a1)
            tau -= rnea(model, cd, q, v2, a2)
            tau *= 0.25
            tau += data.g
        elif self._moving_a[k]:
            tau = self._sym(data.M) @ qdd_d
            tau += data.g
        else:
            tau = data.g.copy()  # (nv,)
        tau -= fb
        return tau

    def deviations(self) -> list[FrameDeviation]:
        """Every tube frame's :class:`~kinteach.control.tube_wrench.FrameDeviation` of the
        last step (m, rad)."""
        return self._deviations()

    def telemetry(self) -> Mapping[str, Any]:
        """The last step's reference and deviations (:func:`kinteach.control.tube_stats.
        telemetry`)."""
        return telemetry(self.frames, self._deviations(), self._k, self._q_d)

    def summary(self) -> dict[str, Any]:
        """``{"tube": {frame: {...}}}`` (:class:`kinteach.control.tube_stats.TubeStatistics`)."""
        return self._stats.summary()

    @property
    def stiffness_matrix(self) -> np.ndarray | None:
        """``K`` (n_imp, n_imp) on the impedance joints, of the last damping update."""
        return self._last_K

    @property
    def damping_matrix(self) -> np.ndarray:
        """``D`` on the impedance-controlled joints (the last one computed)."""
        return self._D


def build(ctx: ControllerContext, refs: Any, options: Mapping[str, Any]) -> TubeController:
    """The ``tube`` plugin of ``kinteach.sim.controllers``: a :class:`TubeController` for a run.

    ``refs.multiframe`` (a ``MultiFrameReferences``) gives q_d: the run resolves it, for a
    multi-frame or joint-space primitive from its frames, for a single frame's position
    reference by the same multi-frame IK with the robot's other tube frames held at their start
    pose (``kinteach.sim.multiframe.single_frame_references``). Options: see
    :func:`resolve_frames` and :func:`load_tube_config`.
    """
    from kinteach.primitive import Primitive  # noqa: F401  (type only)

    options = dict(options)
    unknown = [k for k in options if k not in TOP_KEYS]
    if unknown:
        raise InputError(
            f"tube controller: unknown option {unknown[0]!r}; allowed: " + ", ".join(TOP_KEYS)
        )
    options = with_config(options)
    robot = ctx.robot
    eps_t, eps_r = tube_epsilons(options)
    mf = getattr(refs, "multiframe", None)
    if mf is None:
        raise ValueError(
            "the tube controller needs the run's frame references (refs.multiframe, "
            "kinteach.sim.multiframe.single_frame_references for a single-frame primitive)"
        )
    prim_frames = {tr.name: (tr.radius_t is not None, tr.radius_r is not None)
                   for tr in mf.tracks}  # fmt: skip
    if mf.kind == "joints":
        prim_frames = {}
    specs, _pos_frames = resolve_frames(robot_tube(robot), prim_frames, options)
    model = ctx.model
    n = mf.joint.table[0].shape[0]
    frames = []
    for spec in specs:
        fid = (
            int(robot.frame_id(model, spec.name))
            if robot is not None
            else int(model.getFrameId(spec.name))
        )
        tr = mf.track(spec.name)
        rt = (
            None
            if spec.translation is None
            else radius_table(spec.delta_t, None if tr is None else tr.radius_t, eps_t, n)
        )
        rr = (
            None
            if spec.rotation is None
            else radius_table(spec.delta_r, None if tr is None else tr.radius_r, eps_r, n)
        )
        frames.append(ResolvedFrame(spec, fid, rt, rr))
    # joints that move no tube frame -> joint PD (the neck)
    moved = np.zeros(model.nv, dtype=bool)
    for rf in frames:
        j = int(model.frames[rf.fid].parentJoint)
        for jj in model.supports[j].tolist():
            if jj > 0:
                moved[model.joints[jj].idx_v] = True
    position_joints = tuple(int(i) for i in np.flatnonzero(~moved))
    references = {tr.name: (tr.positions, tr.rotations) for tr in mf.tracks}
    return TubeController(
        ctx,
        mf.joint,
        frames,
        position_joints=position_joints,
        zeta=nonnegative_float(options.get("zeta", DEFAULT_ZETA), "zeta"),
        omega_floor=nonnegative_float(
            options.get("omega_floor", DEFAULT_OMEGA_FLOOR), "omega_floor"
        ),
        damping_every=int(options.get("damping_every", DAMPING_EVERY)),
        references=references,
    )
