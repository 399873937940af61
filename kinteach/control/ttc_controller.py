"""Task Transition Control in the closed loop: ``kinteach run --controller ttc``.

Each 1 ms step:

1. ``f = ||f_e||`` of the latest force estimate (``ctx.estimator.last``; the estimate names the
   touched link and its contact point, the end of that link, [Saveriano2015] IV-B);
2. the Table I rule (:class:`~kinteach.control.transition.TransitionRule`: filter, hysteresis,
   dwell) picks the target definition; the barycentric weights ``w`` move toward it by eq. 2
   (:class:`~kinteach.control.ttc.TaskTransitionController`, order ``s``, no overshoot);
3. the tasks: ``T_ee`` (position from the primitive, orientation ``R0`` held, feedback on the
   tracking error; two levels, position first and the orientation below it, unless the
   primitive carries the frame's orientation: see below), ``T_ic`` (the admittance of eq. 6
   at the contact point, 1-D or 3-D: see below) and, with a null-space primitive, ``T_ns``
   (its frame's position, 3-D);
4. ``qdot^j`` by prioritized IK for the definitions whose weight exceeds ``ACTIVE_WEIGHT`` only
   (a shared prefix is solved once), blended ``qdot = sum_j w_j qdot^j`` (eq. 1), scaled down
   uniformly if a joint would exceed its speed limit;
5. ``qdot`` is integrated into ``q_d`` and tracked by the stiff joint servo
   (:class:`~kinteach.control.position.JointVelocityServo`, + gravity), as the LWR does through
   FRI (docs/design.md 4.4).

With the C kernels (``kinteach.native``) steps 3-5 are one call of ``TTCCore``, which reads the
Jacobian and the poses from views into the loop's Pinocchio Data
(:mod:`~kinteach.control.ttc_core`); steps 1-2 (the rule, the weights, the touch reference, the
transition log) stay in Python. The Python step remains the reference and runs where the core
does not apply (no kernels, ``feedback = commanded``, a Data with mimic-extended Jacobians);
``tests/native/test_ttc_core.py`` checks the two step by step. Which one runs is chosen at
``reset`` (``uses_core``).

The parts: :mod:`~kinteach.control.ttc_options` (``TTCOptions``, the definitions),
:mod:`~kinteach.control.ttc_tasks` (step 3 in Python), :mod:`~kinteach.control.ttc_law` (task
rows, speed limit, brake), :mod:`~kinteach.control.ttc_forms` (the Python step's C or numpy
pieces), :mod:`~kinteach.control.ttc_core` (``TTCCore``) and :mod:`~kinteach.control.ttc_book`
(transitions, errors, trace); the names once defined here stay importable from here.

Definitions (index = Table I's)::

    no null-space primitive:  [T_ee]          [T_ee, T_ic]          [T_ic, T_ee]
    with one (T_ns):          [T_ee, T_ns]    [T_ee, T_ic, T_ns]    [T_ic, T_ee, T_ns]

With a null-space primitive ``T_ic`` sits *above* ``T_ns`` in the weak-push definition
(``DEFINITIONS_TEACH``; :mod:`~kinteach.control.ttc_options` says why).

Two readings of the interaction task, eq. 6 ``xdot_ic = c f_e`` (``TTCOptions.interaction``,
``kinteach run --interaction``): ``along_force`` (default, 1-D, the contact point's speed along
the push) and ``full`` (3-D); :mod:`~kinteach.control.ttc_tasks` says what each does and why the
first is the default. Task feedback is saturated at ``MAX_TASK_SPEED``
(:mod:`~kinteach.control.ttc_law`).

Orientation below the position (``TTCOptions.orientation``, default ``auto``: the run's
``RunReferences.orientation``): for a primitive that gives the frame's position only, ``T_ee``
is solved as two levels, ``T_ee.p`` (3-D position) and right below it ``T_ee.R`` (3-D, ``R0``
held), in every definition where ``T_ee`` leads (``[T_ee]`` is ``[T_ee.p, T_ee.R]``,
``[T_ee, T_ic]`` is ``[T_ee.p, T_ee.R, T_ic]``; the definitions keep Table I's names). Where
the 6-D task is feasible (the 7-DoF LWR away from singularities) the two levels give the same
``qdot`` as the 6-D task; where it is not (a 6-DoF arm whose path cannot keep ``R0``, a
singular wrist) the position is met and the orientation takes what is left, instead of the
damped least-squares compromise of one 6-D task that leaves a position error. Below a strong
push (``[T_ic, T_ee]``) the EE task stays one 6-D task and gives way to the teacher as a whole:
split there, the position held the EE against the 3-D push in the 4 joint directions it leaves
and a weak-threshold teacher's guidance collapsed (docs/house.md, "TTC's readings measured").
``pose`` keeps the 6-D task everywhere (a primitive that carries the orientation).

Grasp/release by touch (``wait_for_touch``): :mod:`kinteach.control.grasp`; while waiting any
touch above ``f_i`` goes straight to ``[T_ic, T_ee]`` (compliant, ``T_ic`` first).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from kinteach.control.grasp import TouchReference
from kinteach.control.prioritized import TaskTerm
from kinteach.control.tasks import T_EE, T_IC
from kinteach.control.transition import TransitionRule
from kinteach.control.ttc import TaskTransitionController
from kinteach.control.ttc_book import TTCBook
from kinteach.control.ttc_core import CoreTask, make_core
from kinteach.control.ttc_forms import Stacks, small_laws_for, stacks_for
from kinteach.control.ttc_law import (
    ACTIVE_WEIGHT,
    DIRECTION_MIN_N,
    LIMIT_BRAKE_S,
    MAX_TASK_SPEED,
    SETTLED_S,
    NullspaceTask,
    brake,
    first_task,
    point_in_frame,
    point_jacobian_rows,
    push_row,
    rotate,
    speed_limit,
)
from kinteach.control.ttc_options import (
    DEFINITIONS_PLAIN,
    DEFINITIONS_TEACH,
    FEEDBACKS,
    INTERACTIONS,
    ORIENTATIONS,
    T_EE_P,
    T_EE_R,
    T_NS,
    TTCOptions,
    definition_name,
)
from kinteach.control.ttc_tasks import PythonTasks

__all__ = [
    "ACTIVE_WEIGHT",
    "DEFINITIONS_PLAIN",
    "DEFINITIONS_TEACH",
    "DIRECTION_MIN_N",
    "FEEDBACKS",
    "INTERACTIONS",
    "LIMIT_BRAKE_S",
    "MAX_TASK_SPEED",
    "ORIENTATIONS",
    "SETTLED_S",
    "T_EE_P",
    "T_EE_R",
    "T_NS",
    "TTCController",
    "TTCOptions",
    "build",
    "definition_name",
    "first_task",
    "point_in_frame",
    "point_jacobian_rows",
    "push_row",
    "rotate",
]


class TTCController:
    """TTC of [Saveriano2015] IV over a stiff joint servo (see the module docstring).

    Args:
        ctx: the loop's ``ControllerContext`` (``estimator`` gives the force estimate).
        refs: ``kinteach.sim.controllers.RunReferences`` (frame, fid, reference, R0, q0,
            nullspace).
        options: :class:`TTCOptions`.
    """

    name = "ttc"
    needs_contact = True

    def __init__(self, ctx: Any, refs: Any, options: TTCOptions) -> None:
        import pinocchio as pin

        from kinteach.control.position import JointVelocityServo

        self._pin = pin
        self._LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.ctx = ctx
        self.opts = options
        self.frame, self.fid = refs.frame, int(refs.fid)
        self.R0 = np.array(refs.R0, dtype=float)  # (3, 3)
        model = ctx.model
        self.nv = int(model.nv)
        self._kdata = model.createData()  # kinematics at q_d (feedback = "commanded")
        self._commanded = options.feedback == "commanded"
        self._ff = options.acceleration_feedforward
        P, V, _ = refs.reference.table
        self.touch = TouchReference(
            P, V, ctx.dt, options.wait_for_touch, goal_position=options.goal_position
        )
        self.ns: NullspaceTask | None = None
        if refs.nullspace is not None:
            ns_frame, ns_fid, ns_ref = refs.nullspace
            Pn, Vn, _ = ns_ref.table
            self.ns = NullspaceTask(ns_frame, int(ns_fid), Pn.tolist(), Vn.tolist(),
                                    np.ascontiguousarray(Pn, dtype=float),
                                    np.ascontiguousarray(Vn, dtype=float))  # fmt: skip
        self.definitions = DEFINITIONS_TEACH if self.ns is not None else DEFINITIONS_PLAIN
        self.names = [definition_name(d) for d in self.definitions]
        self._uses_ic = [T_IC in d for d in self.definitions]
        mode = options.orientation
        if mode == "auto":
            mode = getattr(refs, "orientation", "lower")
        self.orientation_lower = mode == "lower"
        # the stacks solved: T_ee as two levels (position, then orientation) where it leads
        self.stacks = tuple(
            (T_EE_P, T_EE_R, *d[1:]) if mode == "lower" and d[0] == T_EE else d
            for d in self.definitions
        )
        self.rule = TransitionRule(
            options.f_i, options.f_s, options.hysteresis, options.force_filter, options.dwell,
            ctx.dt, release=options.release, latch=options.latch,
        )  # fmt: skip
        self.ttc = TaskTransitionController(
            self.definitions, options.ttc_order, options.ttc_settling, ctx.dt
        )
        self.servo = JointVelocityServo(ctx, q0=refs.q0)
        robot = ctx.robot
        self.v_max = None if robot is None else np.asarray(robot.v_max, dtype=float)
        self._joint_of: dict[str, int] = {}
        self._zero3 = np.zeros(3)
        self._along = options.interaction == "along_force"
        self._inv_dt = 1.0 / ctx.dt
        self._inv_vmax = None if self.v_max is None else 1.0 / self.v_max
        self._e_max2 = (MAX_TASK_SPEED / options.position_gain) ** 2
        self._settled_steps = int(math.ceil(SETTLED_S * options.ttc_settling / 0.3 / ctx.dt))
        self._onehot = []
        for j in range(len(self.definitions)):
            e = np.zeros(len(self.definitions))
            e[j] = 1.0
            e.flags.writeable = False
            self._onehot.append(e)
        self._single = tuple((j,) for j in range(len(self.definitions)))
        self.reset(0.0, np.asarray(refs.q0, dtype=float), np.zeros(self.nv))

    # -- loop contract --------------------------------------------------------------------------
    def reset(self, t0: float, q0: np.ndarray, qd0: np.ndarray) -> None:
        """Start over at ``q0``; the law's form (``TTCCore`` or the Python step, and the
        Python step's C or numpy pieces) is chosen here, from ``kinteach.native.kernels()``."""
        from kinteach import native

        self.servo.reset(t0, q0, qd0)
        self.rule.reset()
        self.ttc = TaskTransitionController(
            self.definitions, self.opts.ttc_order, self.opts.ttc_settling, self.ctx.dt
        )
        self._index = 0
        # the weights start at rest at e_0 (eq. 4-5): stepping eq. 2 would change nothing
        self._held = self._settled_steps
        self._p_ref: Sequence[float] = [0.0, 0.0, 0.0]
        self._ns_ref: Sequence[float] | None = None
        self._ns_k = 0
        self._qdot = np.zeros(self.nv)
        k = native.kernels()
        self._stacks: Stacks = stacks_for(k, self.nv, self.stacks)
        self._laws = small_laws_for(k)
        self._tasks = PythonTasks(self.ctx.model, self.fid, self.R0, self.opts,
                                  self.orientation_lower, self._laws, self._e_max2)  # fmt: skip
        task = CoreTask(self.fid, self.R0, self.ns, self.stacks, self._along, self._e_max2,
                        self.v_max)  # fmt: skip
        self._core = make_core(k, self.ctx, self.servo, self.opts, task)  # or None
        self._step = self._step_python if self._core is None else self._step_core
        self._adapted = self.touch.adapted
        oMf = self.ctx.data.oMf  # the frames' positions as views (Pinocchio updates them in place)
        self._p_views = (oMf[self.fid].translation,
                         None if self.ns is None else oMf[self.ns.fid].translation)  # fmt: skip
        frames = [self.frame] if self.ns is None else [self.frame, self.ns.frame]
        self.book = TTCBook(self.names, frames)

    @property
    def uses_core(self) -> bool:
        """Whether ``step`` runs ``TTCCore`` (chosen at ``reset``), not the Python step."""
        return self._core is not None

    @property
    def transitions(self) -> list[dict[str, Any]]:
        """The rule's changes of target so far: ``{"t", "from", "to", "force_n"}`` each."""
        return self.book.transitions

    @property
    def trace(self) -> dict[str, list]:
        """The per-step trace (``TTCOptions.record``): ``t``, ``w``, ``qdot_norm``, ``bound``,
        ``qdot``."""
        return self.book.trace

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Commanded torque (nv,) [Nm]: TTC's blended qdot through the joint servo."""
        return self._step(t, q, qd)

    # -- steps 1-2, both forms ------------------------------------------------------------------
    def _joint_of_link(self, link: str) -> int:
        """The joint moving the touched link (cached)."""
        j = self._joint_of.get(link)
        if j is None:
            model = self.ctx.model
            j = int(model.frames[model.getFrameId(link)].parentJoint)
            self._joint_of[link] = j
        return j

    def _definition(self, t: float, index: int) -> tuple[np.ndarray, Sequence[int]]:
        """Record a change of the target definition and step eq. 2 toward it: ``(w (l,),
        the active definitions)``."""
        if index != self._index:
            self.book.transition(t, self._index, index, self.rule.filtered_force)
            self._index = index
            self._held = 0
        self.book.steps_in[index] += 1
        # eq. 2; once a target has been held for SETTLED_S the weights equal e_target to
        # rounding, and stepping them changes nothing: skip it
        self._held += 1
        if self._held <= self._settled_steps:
            return self.ttc.step_active(index, ACTIVE_WEIGHT)
        return self._onehot[index], self._single[index]

    def _target(
        self, t: float, raw: int, p_meas: list[float] | None
    ) -> tuple[list[float], tuple[float, float, float], int]:
        """The touch reference ``(p_ref, v_ref)`` and the definition index for the rule's
        ``raw`` target (by touch, a touch ends as the hand lets go: no release time)."""
        touch, rule = self.touch, self.rule
        if not self._adapted:  # the primitive's reference: no waiting phase reads a position
            return *touch.step(t, (), raw > 0), raw
        assert p_meas is not None  # measured whenever the reference is adapted
        touched = raw > 0 and not rule.releasing
        p_ref, v_ref = touch.step(t, p_meas, touched)
        index = 2 if (touched and touch.waiting) else (0 if rule.releasing else raw)
        return p_ref, v_ref, index

    # -- steps 3-5 in TTCCore -------------------------------------------------------------------
    def _step_core(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``step`` with the tasks, stacks, blend, speed limit and servo in ``TTCCore``."""
        core = self._core
        assert core is not None  # bound only with a core
        est = getattr(self.ctx.estimator, "last", None)
        if est is not None and est.link is not None:
            f = core.contact(self._joint_of_link(est.link), est.point, est.f_e)
        else:
            f = core.contact(-1, None, None)
        raw = self.rule.step(f)
        p_view, ns_view = self._p_views
        p_meas = p_view.tolist() if self._adapted else None
        p_ref, v_ref, index = self._target(t, raw, p_meas)
        w, active = self._definition(t, index)
        self._p_ref = p_ref
        ns = self.ns
        k_ns = 0
        if ns is not None:
            k_ns = self._ns_k = int(self.touch.primitive_time(t) * self._inv_dt + 0.5)
        if p_meas is not None:
            self.book.errors[self.frame].add(p_meas, p_ref)
            if ns is not None:
                assert ns_view is not None  # bound with ns at reset
                self.book.errors[ns.frame].add(ns_view.tolist(), ns.at(k_ns)[0])
        nv = self.nv
        qdot, tau, q_next = np.empty(nv), np.empty(nv), np.empty(nv)  # rad/s, Nm, rad
        servo = self.servo  # step 5 in the same call: the servo's law, + M(q) qddot_d
        bound = core.step(w, active, p_ref, v_ref, k_ns, qdot, q, qd, servo.q_d, self._qdot, tau,
                          q_next)  # fmt: skip
        servo.advance(qdot, q_next)
        self._qdot = qdot
        if self.opts.record:
            self.book.record(t, w, qdot, bound)
        return tau

    # -- steps 3-5 in Python (the reference) ----------------------------------------------------
    def _step_python(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``step`` with the tasks, stacks and speed limit below (the core's reference)."""
        pin, data, model, opts = self._pin, self.ctx.data, self.ctx.model, self.opts
        tasks = self._tasks
        est = getattr(self.ctx.estimator, "last", None)
        if est is not None and est.link is not None:
            f_e = est.f_e  # (3,) N, world
            f = math.sqrt(float(f_e @ f_e))
            tasks.touch(self._joint_of_link(est.link), data, est.point)
        else:
            f_e, f = None, 0.0
            tasks.no_estimate()
        raw = self.rule.step(f)
        p_meas = data.oMf[self.fid].translation.tolist()
        if self._commanded:  # closed-loop IK on the commanded joint reference q_d
            kin = self._kdata
            pin.computeJointJacobians(model, kin, self.servo.q_d)
            pin.updateFramePlacements(model, kin)
        else:
            kin = data
        p = kin.oMf[self.fid].translation.tolist() if self._commanded else p_meas
        p_ref, v_ref, index = self._target(t, raw, p_meas)
        w, active = self._definition(t, index)
        terms = tasks.ee(kin, p, p_ref, v_ref)
        self._p_ref = p_ref
        if self._adapted:
            self.book.errors[self.frame].add(p_meas, p_ref)
        ns = self.ns
        if ns is not None:
            r, v = ns.at(int(self.touch.primitive_time(t) * self._inv_dt + 0.5))
            terms[T_NS] = tasks.ns(kin, ns, r, v)
            self._ns_ref = r
            if self._adapted:
                self.book.errors[ns.frame].add(data.oMf[ns.fid].translation.tolist(), r)
        if (self._uses_ic[active[0]] if len(active) == 1 else
                any(self._uses_ic[j] for j in active)):  # fmt: skip
            terms[T_IC] = tasks.ic(kin, self._zero3 if f_e is None else f_e)
        qdots = None  # (l, nv) with several active definitions
        if len(active) == 1:
            j = active[0]
            qdot_j = self._stacks.one(self.stacks[j], terms)
            wj = w[j]
            qdot = qdot_j if wj == 1.0 else wj * qdot_j  # (nv,) eq. 1 (others < ACTIVE_WEIGHT)
            b = float(np.linalg.norm(qdot_j)) if opts.record else 0.0
        else:
            qdot_j = None
            qdots = self._stacks.many(active, terms)  # (l, nv)
            qdot = w @ qdots  # (nv,) eq. 1
            b = max(float(np.linalg.norm(qdots[j])) for j in active) if opts.record else 0.0
        q0_norm = 0.0
        if self._inv_vmax is not None:
            ratio = max(map(abs, (qdot * self._inv_vmax).tolist()))
            if ratio > 1.0:
                qdot, q0_norm = self._speed_limit(qdot, terms, active, qdots, qdot_j)
        servo = self.servo
        qdot = brake(qdot, servo.q_d, servo.q_min, servo.q_max)
        if opts.record:
            self.book.record(t, w, qdot, max(b, q0_norm))
        return self._servo_torque(t, q, qd, qdot)

    def _speed_limit(
        self,
        qdot: np.ndarray,
        terms: Mapping[str, TaskTerm],
        active: Sequence[int],
        qdots: np.ndarray | None,
        qdot_one: np.ndarray | None,
    ) -> tuple[np.ndarray, float]:
        """:func:`~kinteach.control.ttc_law.speed_limit` with ``qdot^0`` taken from this
        step's solutions when the free-motion definition was solved, else solved here."""
        if qdots is not None and 0 in active:
            q0 = qdots[0]
        elif qdot_one is not None and len(active) == 1 and active[0] == 0:
            q0 = qdot_one
        else:
            q0 = self._stacks.one(self.stacks[0], terms)
        v, inv_v = self.v_max, self._inv_vmax
        assert v is not None and inv_v is not None  # called only with the robot's speed limits
        stacks, position = self._stacks, self.stacks[0][:1]  # [T_ee.p]
        solve_position = (lambda: stacks.one(position, terms)) if self.orientation_lower else None
        return speed_limit(qdot, q0, v, inv_v, solve_position)

    def _servo_torque(
        self, t: float, q: np.ndarray, qd: np.ndarray, qdot: np.ndarray
    ) -> np.ndarray:
        """Step 5: ``qdot`` through the joint servo (+ ``M(q) qddot_d``), torque (nv,) [Nm]."""
        self.servo.command(qdot)
        tau = self.servo.step(t, q, qd)
        if self._ff:  # + M(q) qddot_d, qddot_d by the backward difference; M's upper triangle
            tau = self._laws.add_inertia(tau, self._inv_dt, self.ctx.data.M, qdot, self._qdot)
        self._qdot = qdot
        return tau

    # -- reports --------------------------------------------------------------------------------
    def telemetry(self) -> Mapping[str, Any]:
        """``ttc_definition`` (the rule's target), ``ttc_weights`` (l,), ``ref`` {frame:
        (p_ref (3,) m, R_ref (3, 3) | None)} for the EE and the null-space frame, ``q_ref``,
        ``qdot_cmd`` (nv,) rad/s, ``ttc_force_n`` (the filtered force norm)."""
        ref: dict[str, tuple[Sequence[float], np.ndarray | None]] = {
            self.frame: (self._p_ref, self.R0)
        }
        ns = self.ns
        if ns is not None and self._core is not None:  # the row the core used
            ref[ns.frame] = (ns.at(self._ns_k)[0], None)
        elif ns is not None and self._ns_ref is not None:
            ref[ns.frame] = (self._ns_ref, None)
        return {
            "ttc_definition": self.names[self._index],
            "ttc_weights": self.ttc.weights,
            "ttc_force_n": self.rule.filtered_force,
            "ref": ref,
            "q_ref": self.servo.q_d,
            "qdot_cmd": self._qdot,
        }

    def summary(self) -> dict[str, Any]:
        """``{"ttc": {...}}`` (definitions, transitions, time per definition, thresholds, the
        touch-set positions) and, when the reference was adapted by touch, ``frames`` errors
        against the reference actually commanded (docs/design.md 3.6)."""
        opts = self.opts
        out: dict[str, Any] = {
            "ttc": {
                "definitions": list(self.names),
                "transitions": list(self.book.transitions),
                "time_in_definition_s": self.book.time_in_definition(self.ctx.dt),
                "f_i": opts.f_i,
                "f_s": opts.f_s,
                "c": opts.admittance,
                "interaction": opts.interaction,
                "orientation": "lower" if self.orientation_lower else "pose",
                "order_s": opts.ttc_order,
                "settling_time_s": opts.ttc_settling,
                "nullspace_frame": None if self.ns is None else self.ns.frame,
                "final_weights": [round(float(x), 9) for x in self.ttc.weights],
                "touch": self.touch.as_dict(),
            }
        }
        if self.touch.adapted:
            # replaces the loop's errors, which are against the unadapted primitive
            out["frames"] = self.book.frame_errors()
        return out


def build(ctx: Any, refs: Any, options: Mapping[str, Any]) -> TTCController:
    """The ``ttc`` plugin of ``kinteach.sim.controllers``: a :class:`TTCController`."""
    opts = options if isinstance(options, TTCOptions) else TTCOptions.from_mapping(options)
    return TTCController(ctx, refs, opts)
