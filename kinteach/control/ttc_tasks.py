"""Step 3 of TTC in Python: the task terms ``(J, xdot)`` of ``T_ee``, ``T_ic`` and ``T_ns``.

``kinteach.control.ttc_controller``'s docstring gives the tasks; ``TTCCore`` builds the same
terms in C (``tests/native/test_ttc_core.py``). Jacobians are world-aligned
(``LOCAL_WORLD_ALIGNED``), positions in m, velocities in m/s and rad/s.

Two readings of the interaction task, eq. 6 ``xdot_ic = c f_e`` (``TTCOptions.interaction``,
``kinteach run --interaction``), with ``J_C`` the contact point's (3, nv) Jacobian:

- ``along_force`` (default), 1-D: ``n^T J_C qdot = c ||f_e||``, ``n = f_e / ||f_e||``. The
  teacher's force commands the contact point's speed *along the push*; what the point does
  perpendicular to it is left to the other tasks. ``[T_ic, T_ee]`` has 1 + 6 = 7 rows on the
  7-DoF LWR, so both tasks are met whenever the stack is nonsingular: a push that the EE task
  can follow (on the elbow, along its self-motion) leaves the EE where it was even with
  ``T_ic`` first (seed 000 V-A.2 i: "``T_ee`` and ``T_ic`` are not in conflict"), and a push
  on the EE moves it along the push at ``c ||f_e||`` while the EE task keeps the orientation
  and the motion across the push. ``n`` is held while ``||f_e|| < DIRECTION_MIN_N`` and the
  task velocity is ``c n^T f_e``, continuous as the force fades.
- ``full``, 3-D: ``J_C qdot = c f_e``. Also demands *zero* velocity of the contact point
  perpendicular to the push. A human teacher's hand goes where the link goes; a push of fixed
  world direction does not: on the elbow it drifts off the self-motion as the elbow swings,
  and with ``T_ic`` first the 3 + 6 = 9 rows conflict, so the EE gives (docs/house.md, "TTC's
  readings measured").

Why ``along_force`` is the default: eq. 6 is an admittance, a force commands a velocity; a
teacher who pushes in one direction states a speed in that direction and nothing about the
others (a hand pushing a link goes along with it sideways). Reading the zero components of
``f_e`` across the push as "hold still there" adds two constraints the teacher never gave, and
those are what conflicted with ``T_ee`` (the seed 000 experiments with both readings:
docs/house.md, "TTC's readings measured"). ``full`` remains for comparison and for a teacher
model whose hand follows the link.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from kinteach.control.prioritized import TaskTerm
from kinteach.control.tasks import T_EE
from kinteach.control.ttc_forms import SmallLaws
from kinteach.control.ttc_law import (
    DIRECTION_MIN_N,
    Contact,
    NullspaceTask,
    clip_error,
    point_in_frame,
    point_jacobian_rows,
    rotate,
)
from kinteach.control.ttc_options import T_EE_P, T_EE_R, TTCOptions


class PythonTasks:
    """The task terms of one controller, with the state they carry between steps (the contact
    point, the push direction).

    Args:
        model: the Pinocchio model.
        fid: the EE frame's id; ``R0`` (3, 3) the orientation ``T_ee`` holds.
        opts: the controller's options (gains, admittance ``c``, reading of eq. 6).
        split: ``T_ee`` also as the two levels ``T_ee.p``, ``T_ee.R`` (orientation below).
        laws: the products' form (:class:`~kinteach.control.ttc_forms.SmallLaws`).
        e_max2: m^2, the squared clip of position errors.
    """

    def __init__(self, model: Any, fid: int, R0: np.ndarray, opts: TTCOptions, split: bool,
                 laws: SmallLaws, e_max2: float) -> None:  # fmt: skip
        import pinocchio as pin

        self._pin, self._LWA = pin, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.model, self.fid, self.R0, self.opts = model, fid, R0, opts
        self.split, self.laws, self.e_max2 = split, laws, e_max2
        self.along = opts.interaction == "along_force"
        self.rebuild_offset = opts.feedback == "commanded"  # the point moves with q_d's pose
        nv = model.nv
        self._zero = (np.zeros((1, nv)), np.zeros(1)) if self.along else (np.zeros((3, nv)),
                                                                           np.zeros(3))  # fmt: skip
        self.contact: Contact | None = None
        self.n: tuple[float, float, float] | None = None  # along_force: push direction, world

    def touch(self, joint: int, data: Any, point: np.ndarray) -> None:
        """A new estimate on the link of ``joint`` at the world ``point`` (3,): kept as
        :class:`~kinteach.control.ttc_law.Contact` (``local = R^T (p - o)`` at ``data``'s pose
        of the joint, and ``p - o``)."""
        Mj = data.oMi[joint]
        local, d = point_in_frame(Mj.rotation.tolist(), Mj.translation.tolist(), point.tolist())
        self.contact = Contact(joint, local, d)

    def no_estimate(self) -> None:
        """A step without an estimate: ``p - o`` is stale, ``R local`` is used from now on."""
        c = self.contact
        if c is not None and c.offset is not None:
            self.contact = c._replace(offset=None)

    def ee(
        self, kin: Any, p: Sequence[float], p_ref: Sequence[float], v_ref: Sequence[float]
    ) -> dict[str, TaskTerm]:
        """``T_ee`` at the kinematics ``kin`` (the frame at ``p`` (3,), m): ``xdot = [v_ref +
        K_p e_p (clipped); K_o vee(log(R0 R^T))]``, 6-D, and its two levels when split."""
        opts = self.opts
        kp, ko = opts.position_gain, opts.orientation_gain
        e0, e1, e2 = clip_error(p_ref[0] - p[0], p_ref[1] - p[1], p_ref[2] - p[2], self.e_max2)
        w_rot = self.laws.rotation_error(self.R0, kin.oMf[self.fid].rotation)  # rad
        xdot = np.array([v_ref[0] + kp * e0, v_ref[1] + kp * e1, v_ref[2] + kp * e2,
                         ko * w_rot[0], ko * w_rot[1], ko * w_rot[2]])  # fmt: skip
        J = self._pin.getFrameJacobian(self.model, kin, self.fid, self._LWA)  # (6, nv)
        terms = {T_EE: TaskTerm(J, xdot)}  # [T_ic, T_ee] solves it as one 6-D task
        if self.split:  # where it leads: position (3,), then orientation (3,)
            terms[T_EE_P] = TaskTerm(J[:3], xdot[:3])
            terms[T_EE_R] = TaskTerm(J[3:], xdot[3:])
        return terms

    def ic(self, kin: Any, f_e: np.ndarray) -> TaskTerm:
        """``T_ic`` on the contact point's Jacobian ``J_C`` (3, nv) (eq. 6) for the force
        ``f_e`` (3,) N.

        ``full``: ``(J_C, c f_e)``, 3 rows. ``along_force``: ``(n^T J_C, c n^T f_e)``, 1 row,
        ``n`` the push direction (held while ``||f_e|| < DIRECTION_MIN_N``). A zero task (no
        row the IK can use) before any contact or any direction is known.
        """
        along = self.along
        if along:
            fx, fy, fz = f_e.tolist()
            f2 = fx * fx + fy * fy + fz * fz
            if f2 >= DIRECTION_MIN_N * DIRECTION_MIN_N:
                k = 1.0 / math.sqrt(f2)
                self.n = (fx * k, fy * k, fz * k)
        n, contact = self.n, self.contact
        if contact is None or (along and n is None):
            return TaskTerm(*self._zero)
        j, r = contact.joint, contact.offset
        if r is None or self.rebuild_offset:  # r = R local at the current pose of the joint
            r = rotate(kin.oMi[j].rotation.tolist(), contact.local)  # p - o, world
        J = self._pin.getJointJacobian(self.model, kin, j, self._LWA)  # (6, nv)
        c = self.opts.admittance
        if along:
            assert n is not None  # returned above otherwise
            xdot = c * (n[0] * fx + n[1] * fy + n[2] * fz)  # c n^T f_e, m/s
            return TaskTerm(self.laws.push_row(J, r, n), np.array([xdot]))
        J_c = point_jacobian_rows(J, r)  # (3, nv) v_p = v_o + w x r = (Jv - [r]_x Jw) qd
        return TaskTerm(J_c, c * f_e)

    def ns(self, kin: Any, ns: NullspaceTask, r: Sequence[float], v: Sequence[float]) -> TaskTerm:
        """``T_ns``: the null-space frame's position toward ``r`` (3,) m at ``v`` (3,) m/s,
        ``v + K_p e`` (clipped), 3-D."""
        pn = kin.oMf[ns.fid].translation.tolist()
        e0, e1, e2 = clip_error(r[0] - pn[0], r[1] - pn[1], r[2] - pn[2], self.e_max2)
        kp = self.opts.position_gain
        J = self._pin.getFrameJacobian(self.model, kin, ns.fid, self._LWA)[:3]  # (3, nv)
        return TaskTerm(J, np.array([v[0] + kp * e0, v[1] + kp * e1, v[2] + kp * e2]))
