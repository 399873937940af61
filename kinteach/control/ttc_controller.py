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
Jacobian and the poses from views into the loop's Pinocchio Data (``_make_core``); steps 1-2
(the rule, the weights, the touch reference, the transition log) stay in Python. The Python
laws below remain the reference and run where the core does not apply (no kernels,
``feedback = commanded``, a Data with mimic-extended Jacobians); ``tests/native/test_ttc_core.py``
checks the two step by step.

Definitions (index = Table I's)::

    no null-space primitive:  [T_ee]          [T_ee, T_ic]          [T_ic, T_ee]
    with one (T_ns):          [T_ee, T_ns]    [T_ee, T_ic, T_ns]    [T_ic, T_ee, T_ns]

With a null-space primitive ``T_ic`` sits *above* ``T_ns`` in the weak-push definition
(``DEFINITIONS_TEACH``, the order of ``kinteach.control.tasks.DEFINITIONS_NULLSPACE``). On the
7-DoF LWR ``T_ee`` (6-D) leaves one redundant direction (the elbow's self-motion); a 3-D
``T_ns`` takes it all, so a ``T_ic`` below it would get nothing and a weak push on the elbow
could never reshape the elbow motion -- which is exactly what null-space teaching needs (seed
000 V-A.2: the elbow is taught with ``f_i = 5 N`` while the EE error stays < 3 mm). With
``[T_ee, T_ic, T_ns]`` the push drives the self-motion (the EE keeps its task), the elbow
primitive takes over again when the touch ends, and a push on the EE (whose ``T_ic`` is fully
inside ``T_ee``'s span, so projects to nothing) still leaves ``T_ns`` in charge.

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
  and with ``T_ic`` first the 3 + 6 = 9 rows conflict, so the EE gives (measured with the
  a-thresholds push, 20 N on the forearm: 13-15 mm of EE deviation with ``T_ic`` first, 0.95 mm
  with it below ``T_ee``).

Why ``along_force`` is the default: eq. 6 is an admittance, a force commands a velocity; a
teacher who pushes in one direction states a speed in that direction and nothing about the
others (a hand pushing a link goes along with it sideways). Reading the zero components of
``f_e`` across the push as "hold still there" adds two constraints the teacher never gave, and
those are what conflicted with ``T_ee``. Measured on the seed 000 experiments (short setting,
along_force vs full): a-thresholds EE deviation 0.95 mm for every f_s vs 14.8 / 0.95 / 12.8 mm
(f_s = 5 / 30 / 15 N); a-goal goal residual after three refinements 4.8 vs 4.7 mm; a-elbow EE
deviation while taught 0.6 vs 0.3 mm (both < 3 mm); a-controllers, 25 N on the EE for 3 s: the
EE moves 195 mm along the push and keeps to its reference across it vs 637 mm (the 3-D task
also stops the EE from following its reference across the push). ``full`` remains for
comparison and for a teacher model whose hand follows the link.

Task feedback is saturated: the position error fed back is clipped to ``MAX_TASK_SPEED / K_p``,
so returning to the reference after the teacher let go (the EE may be centimetres away after a
strong push) runs at most at ``MAX_TASK_SPEED`` (plus the reference's own velocity).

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
split there, the position held the EE against the 3-D push in the 4 joint directions it leaves,
and a-thresholds' guidance with f_s = 5 N (contact displacement per newton) fell from above
1.2x to 0.13x that of f_s = 30 N.
``pose`` keeps the 6-D task everywhere (a primitive that carries the orientation).

Grasp/release by touch (``wait_for_touch``): :mod:`kinteach.control.grasp`; while waiting any
touch above ``f_i`` goes straight to ``[T_ic, T_ee]`` (compliant, ``T_ic`` first).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
from scipy.linalg import get_blas_funcs

from kinteach.control.grasp import TOUCH_MODES, TouchReference
from kinteach.control.prioritized import (
    DEFAULT_DAMPING,
    DEFAULT_RANK_TOL,
    CholeskyMemo,
    TaskTerm,
    cholesky_step,
    prioritized_step,
)
from kinteach.control.tasks import ORIENTATION_GAIN, POSITION_GAIN, T_EE, T_IC
from kinteach.control.transition import TransitionRule
from kinteach.control.ttc import TaskTransitionController
from kinteach.errors import InputError

# dsymv: y = alpha A x from A's upper (lower=0) triangle only
(_symv,) = get_blas_funcs(("symv",), dtype=np.float64)

T_NS = "T_ns"
T_EE_P = "T_ee.p"
T_EE_R = "T_ee.R"
ORIENTATIONS = ("auto", "lower", "pose")
"""``TTCOptions.orientation``: ``lower``, ``T_ee`` as position then orientation (two levels);
``pose``, one 6-D task; ``auto``, the run's choice (``lower`` for a position-only primitive)."""
DEFINITIONS_PLAIN: tuple[tuple[str, ...], ...] = ((T_EE,), (T_EE, T_IC), (T_IC, T_EE))
DEFINITIONS_TEACH: tuple[tuple[str, ...], ...] = (
    (T_EE, T_NS),
    (T_EE, T_IC, T_NS),
    (T_IC, T_EE, T_NS),
)
"""Table I with a null-space primitive; ``T_ic`` above ``T_ns`` (see the module docstring)."""

ACTIVE_WEIGHT = 1e-6
"""Definitions with a smaller weight are not solved: qdot changes by < 1e-6 * max ||qdot^j||."""

SETTLED_S = 3.0
"""s, for the default 0.3 s settling time (scaled with ``ttc_settling``: 10 settling times): a
target held this long has weights equal to e_target within ~1e-20 (all poles at -omega, omega
~ 19/s), so eq. 2 is no longer stepped until the target changes."""

FEEDBACKS = ("commanded", "measured")
"""Where the task errors are taken (``TTCOptions.feedback``)."""

INTERACTIONS = ("along_force", "full")
"""Readings of eq. 6 (``TTCOptions.interaction``; the module docstring says what each does)."""

DIRECTION_MIN_N = 1.0
"""N: ``along_force`` takes the push direction ``n = f_e / ||f_e||`` from estimates at least
this strong and holds it below (a fading or noisy estimate keeps the last direction; the task
velocity ``c n^T f_e`` then falls continuously to 0 with the force)."""

LIMIT_BRAKE_S = 0.05
"""s: the commanded speed of a joint toward its limit is at most its distance to the limit over
this time (``q_d`` then nears the limit exponentially instead of reaching it at full speed).
Without it a joint driven into its limit by the tasks ran its servo's reference into the clip at
up to 2 rad/s, overshot into the simulated end stop and pressed there (justin19's elbow under
the dance's rising hand: -58 N m read by the observer as a contact, then T_ic took over). Acts
only within ``v_max * LIMIT_BRAKE_S`` (0.1-0.18 rad) of a limit."""

MAX_TASK_SPEED = 0.25
"""m/s: largest feedback velocity of a position task (the error is clipped to this / K_p)."""


def first_task(term: TaskTerm, project: bool) -> tuple[np.ndarray | None, np.ndarray | None]:
    """First level of prioritized IK by Cholesky, when it provably equals the SVD path.

    ``prioritized_step(term, None, None, nv)`` inverts singular values ``sigma >= eps =
    sqrt(2) lambda`` exactly; :func:`~kinteach.control.prioritized.cholesky_step` gives the
    same ``qdot = J^T (J J^T)^-1 xdot`` and ``N = I - W^T W`` (``W = L^-1 J``) when it can
    certify that every ``sigma >= eps``. (``prioritized_step`` takes this path itself.)

    Returns:
        ``(qdot (nv,), N (nv, nv) | None)``, or ``(None, None)`` when the bound cannot certify
        the condition (near a singularity): then use ``prioritized_step``.
    """
    J, xdot = term
    out = cholesky_step(J, xdot, None, None, J.shape[1], project=project)
    return (None, None) if out is None else out


def push_row(J: np.ndarray, r: Sequence[float], n: Sequence[float]) -> np.ndarray:
    """``n^T J_C`` (1, nv): the contact point's speed along ``n`` per joint velocity.

    ``J`` (6, nv) is the world-aligned Jacobian ``[Jv; Jw]`` of a joint frame, ``r`` (3,) the
    contact point minus that frame's origin (world) and ``n`` (3,) a unit direction (world).
    With ``J_C = Jv - [r]_x Jw`` (the point's (3, nv) Jacobian) and ``n^T [r]_x w = -(r x n)^T
    w``: ``n^T J_C = [n; r x n]^T J``, one (6,) @ (6, nv) product.
    """
    rx, ry, rz = r
    n0, n1, n2 = n
    a = np.array([n0, n1, n2, ry * n2 - rz * n1, rz * n0 - rx * n2, rx * n1 - ry * n0])  # (6,)
    return (a @ J).reshape(1, -1)  # (1, nv)


def point_jacobian_rows(J: np.ndarray, r: Sequence[float]) -> np.ndarray:
    """``J_C = Jv - [r]_x Jw = [I, -[r]_x] J`` (3, nv): the Jacobian of the point ``r`` (3,)
    (world, relative to the frame's origin) fixed to the frame whose world-aligned Jacobian
    ``[Jv; Jw]`` is ``J`` (6, nv); one (3, 6) @ (6, nv) product."""
    rx, ry, rz = r
    K = np.array(
        [
            [1.0, 0.0, 0.0, 0.0, rz, -ry],
            [0.0, 1.0, 0.0, -rz, 0.0, rx],
            [0.0, 0.0, 1.0, ry, -rx, 0.0],
        ]
    )  # (3, 6)
    return K @ J  # (3, nv)


def point_in_frame(
    R: Sequence[Sequence[float]], o: Sequence[float], p: Sequence[float]
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """``(R^T (p - o), p - o)`` in Python floats: the world point ``p`` (3,) in the frame of
    rotation ``R`` (3, 3) and origin ``o`` (3,) (``SE3(R, o).actInv(p)``), and its world
    offset from the origin."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    d0, d1, d2 = p[0] - o[0], p[1] - o[1], p[2] - o[2]
    local = (
        r00 * d0 + r10 * d1 + r20 * d2,
        r01 * d0 + r11 * d1 + r21 * d2,
        r02 * d0 + r12 * d1 + r22 * d2,
    )
    return local, (d0, d1, d2)


def rotate(R: Sequence[Sequence[float]], x: Sequence[float]) -> tuple[float, float, float]:
    """``R x`` (3,) in Python floats, ``R`` (3, 3) as nested lists."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    x0, x1, x2 = x
    return (
        r00 * x0 + r01 * x1 + r02 * x2,
        r10 * x0 + r11 * x1 + r12 * x2,
        r20 * x0 + r21 * x1 + r22 * x2,
    )


def definition_name(definition: tuple[str, ...]) -> str:
    """``"[T_ee, T_ic]"`` for ``("T_ee", "T_ic")``."""
    return "[" + ", ".join(definition) + "]"


@dataclass(frozen=True, slots=True)
class TTCOptions:
    """Options of the TTC controller; the keys of ``--controller-config`` and of
    ``RunConfig.controller_options`` (``kinteach run`` flags in brackets).

    Attributes:
        f_i: insertion threshold of ``T_ic``, N (``--f-i``; Table I).
        f_s: priority switching threshold, N, >= f_i (``--f-s``).
        admittance: ``c`` of ``xdot_ic = c f_e``, m/(N s) (``--admittance``; eq. 6).
        ttc_order: ``s`` of eq. 2, integer 0..6 (``--ttc-order``).
        ttc_settling: 2 % settling time of one transition, s (``--ttc-settling``).
        hysteresis: rule hysteresis band, N, in [0, f_i).
        force_filter: time constant of the force low-pass, s.
        dwell: minimum time between two rule changes, s.
        release: time the force must stay low before the rule falls, s
            (:class:`~kinteach.control.transition.TransitionRule`).
        latch: once ``T_ic`` leads, keep it until the force falls below ``f_i - hysteresis``.
        position_gain, orientation_gain: ``K_p``, ``K_o`` of the task feedback, 1/s.
        interaction: reading of eq. 6 (``--interaction``): ``along_force`` (default, 1-D:
            ``n^T xdot_C = c n^T f_e``, n the push direction) or ``full`` (3-D:
            ``xdot_C = c f_e``); see the module docstring.
        feedback: ``measured`` (default: task errors and Jacobians at the measured ``q``, so
            the EE task also corrects the servo's deflection under a push) or ``commanded``
            (at the integrated joint reference ``q_d``: closed-loop IK on the kinematic state
            the servo is commanded, as a kinematic controller over FRI does).
        acceleration_feedforward: add ``M(q) qddot_d`` (the finite difference of the
            commanded ``qdot``) to the servo's torque, as the position controller does.
        orientation: ``auto`` (default), ``lower`` or ``pose`` (:data:`ORIENTATIONS`; the
            module docstring).
        wait_for_touch: ``none``, ``start``, ``goal``, ``both`` (``--wait-for-touch``).
        goal_position: a release position stored earlier, (3,) m, or None.
        record: keep a per-step trace (weights, ||qdot||, max_j ||qdot^j||, qdot) for tests.
    """

    f_i: float = 5.0
    f_s: float = 15.0
    admittance: float = 0.005
    ttc_order: int = 1
    ttc_settling: float = 0.3
    hysteresis: float = 3.0
    force_filter: float = 0.05
    dwell: float = 0.05
    release: float = 1.0
    latch: bool = True
    position_gain: float = POSITION_GAIN
    orientation_gain: float = ORIENTATION_GAIN
    interaction: str = "along_force"
    feedback: str = "measured"
    acceleration_feedforward: bool = True
    orientation: str = "auto"
    wait_for_touch: str = "none"
    goal_position: tuple[float, float, float] | None = None
    record: bool = False

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any], path: Any = None) -> TTCOptions:
        """Validated options from a mapping; InputError naming the key (and ``path``)."""
        allowed = [f.name for f in fields(cls)]
        for key in options:
            if key not in allowed:
                raise InputError(
                    f"unknown TTC option {key!r}; allowed: {', '.join(allowed)}", path=path
                )
        vals = dict(options)
        for key in ("f_i", "f_s", "admittance", "ttc_settling", "hysteresis", "force_filter",
                    "dwell", "release", "position_gain", "orientation_gain"):  # fmt: skip
            if key in vals:
                v = vals[key]
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise InputError(
                        f"TTC option {key} = {v!r}: must be a finite number", path=path
                    )
                vals[key] = float(v)
        if "ttc_order" in vals:
            v = vals["ttc_order"]
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 6:
                raise InputError(
                    f"TTC option ttc_order = {v!r}: must be an integer in 0..6", path=path
                )
        if "feedback" in vals and vals["feedback"] not in FEEDBACKS:
            raise InputError(
                f"TTC option feedback = {vals['feedback']!r}: must be one of "
                + ", ".join(FEEDBACKS),
                path=path,
            )
        if "interaction" in vals and vals["interaction"] not in INTERACTIONS:
            raise InputError(
                f"TTC option interaction = {vals['interaction']!r}: must be one of "
                + ", ".join(INTERACTIONS),
                path=path,
            )
        if "orientation" in vals and vals["orientation"] not in ORIENTATIONS:
            raise InputError(
                f"TTC option orientation = {vals['orientation']!r}: must be one of "
                + ", ".join(ORIENTATIONS),
                path=path,
            )
        if "latch" in vals and not isinstance(vals["latch"], bool):
            raise InputError(
                f"TTC option latch = {vals['latch']!r}: must be true or false", path=path
            )
        if "acceleration_feedforward" in vals and not isinstance(
            vals["acceleration_feedforward"], bool
        ):
            raise InputError(
                f"TTC option acceleration_feedforward = {vals['acceleration_feedforward']!r}: "
                "must be true or false",
                path=path,
            )
        if "wait_for_touch" in vals and vals["wait_for_touch"] not in TOUCH_MODES:
            raise InputError(
                f"TTC option wait_for_touch = {vals['wait_for_touch']!r}: must be one of "
                + ", ".join(TOUCH_MODES),
                path=path,
            )
        if vals.get("goal_position") is not None:
            g = vals["goal_position"]
            ok = isinstance(g, list | tuple) and len(g) == 3
            ok = ok and all(isinstance(x, int | float) and math.isfinite(x) for x in g)
            if not ok:
                raise InputError(
                    f"TTC option goal_position = {g!r}: must be 3 numbers (m)", path=path
                )
            vals["goal_position"] = tuple(float(x) for x in g)
        opts = cls(**vals)
        checks = (
            ("f_i", opts.f_i > 0.0, "> 0 N"),
            ("f_s", opts.f_s >= opts.f_i, f">= f_i = {opts.f_i} N"),
            ("admittance", opts.admittance > 0.0, "> 0 m/(N s)"),
            ("ttc_settling", opts.ttc_settling > 0.0, "> 0 s"),
            ("hysteresis", 0.0 <= opts.hysteresis < opts.f_i, f"in [0, f_i = {opts.f_i}) N"),
            ("force_filter", opts.force_filter >= 0.0, ">= 0 s"),
            ("dwell", opts.dwell >= 0.0, ">= 0 s"),
            ("release", opts.release >= 0.0, ">= 0 s"),
            ("position_gain", opts.position_gain > 0.0, "> 0 1/s"),
            ("orientation_gain", opts.orientation_gain > 0.0, "> 0 1/s"),
        )
        for key, ok, allowed_range in checks:
            if not ok:
                raise InputError(
                    f"TTC option {key} = {getattr(opts, key)!r}: must be {allowed_range}", path=path
                )
        return opts

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping (JSON-ready)."""
        d = asdict(self)
        if d["goal_position"] is not None:
            d["goal_position"] = list(d["goal_position"])
        return d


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
        self.ns = None
        if refs.nullspace is not None:
            ns_frame, ns_fid, ns_ref = refs.nullspace
            Pn, Vn, _ = ns_ref.table
            self.ns = (ns_frame, int(ns_fid), Pn.tolist(), Vn.tolist(), Pn.shape[0] - 1)
            self._ns_tables = (np.ascontiguousarray(Pn, dtype=float),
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
        self._extended = {d[:k] for d in self.stacks for k in range(1, len(d))}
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
        self._Z3 = np.zeros((3, self.nv))
        self._zero3 = np.zeros(3)
        self._Z1 = np.zeros((1, self.nv))
        self._zero1 = np.zeros(1)
        self._along = options.interaction == "along_force"
        self._zero_nv = np.zeros(self.nv)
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
        self.servo.reset(t0, q0, qd0)
        self.rule.reset()
        self.ttc = TaskTransitionController(
            self.definitions, self.opts.ttc_order, self.opts.ttc_settling, self.ctx.dt
        )
        self._index = 0
        # the weights start at rest at e_0 (eq. 4-5): stepping eq. 2 would change nothing
        self._held = self._settled_steps
        # (joint id, point in joint frame, p - o world | None): _contact_point
        self._contact: tuple[int, tuple, tuple | None] | None = None
        self._n: tuple[float, float, float] | None = None  # along_force: push direction, world
        self._p_ref: list[float] = [0.0, 0.0, 0.0]
        self._ns_ref: list[float] | None = None
        self._qdot = np.zeros(self.nv)
        self._kin = self.ctx.data
        self._memo = CholeskyMemo()  # levels where the Cholesky path declined (cost only)
        from kinteach import native

        k = native.kernels()  # prioritized_solve: a definition's whole stack in C, or None
        self._stack_solve = None if k is None else k.prioritized_solve
        self._k = k  # log3_of_product, push_row, symv_add (None: numpy)
        self._core = self._make_core()  # the whole velocity law in C, or None
        self._adapted = self.touch.adapted
        self._ns_k = 0
        self._w_rot = np.empty(3)
        self.transitions: list[dict[str, Any]] = []
        self._steps_in = [0] * len(self.definitions)
        # n, sum e^2, max e^2, last position (only kept when touch adapts the reference)
        self._err = {self.frame: [0, 0.0, 0.0, (0.0, 0.0, 0.0)]}
        if self.ns is not None:
            self._err[self.ns[0]] = [0, 0.0, 0.0, (0.0, 0.0, 0.0)]
        self.trace: dict[str, list] = {"t": [], "w": [], "qdot_norm": [], "bound": [], "qdot": []}

    def _contact_point(self, est: Any) -> None:
        """Remember the touched link's joint and the contact point in that joint's frame.

        Stored as ``(joint, local, d)``: ``local = R^T (p - o)`` (3 floats, the point in the
        joint's frame at this step's ``data``) and ``d = p - o`` (world), which is ``R local``
        at this step; ``d`` is dropped (None) at the first step without a new estimate, after
        which ``R local`` is taken at the current joint pose.
        """
        j = self._joint_of_link(est.link)
        Mj = self.ctx.data.oMi[j]
        local, d = point_in_frame(
            Mj.rotation.tolist(), Mj.translation.tolist(), est.point.tolist()
        )  # = Mj.actInv(p), p - o
        self._contact = (j, local, d)

    def _ic_term(self, f_e: np.ndarray) -> TaskTerm:
        """``T_ic`` on the contact point's Jacobian ``J_C`` (3, nv) (eq. 6; module docstring).

        ``full``: ``(J_C, c f_e)``, 3 rows. ``along_force``: ``(n^T J_C, c n^T f_e)``, 1 row,
        ``n`` the push direction (held while ``||f_e|| < DIRECTION_MIN_N``). A zero task (no
        row the IK can use) before any contact or any direction is known.
        """
        along = self._along
        if along:
            fx, fy, fz = f_e.tolist()
            f2 = fx * fx + fy * fy + fz * fz
            if f2 >= DIRECTION_MIN_N * DIRECTION_MIN_N:
                k = 1.0 / math.sqrt(f2)
                self._n = (fx * k, fy * k, fz * k)
        n = self._n
        if self._contact is None or (along and n is None):
            return TaskTerm(self._Z1 if along else self._Z3, self._zero1 if along else self._zero3)
        j, local, r = self._contact
        data = self._kin
        if r is None or self._commanded:  # r = R local at the current pose of the joint
            r = rotate(data.oMi[j].rotation.tolist(), local)  # p - o, world
        J = self._pin.getJointJacobian(self.ctx.model, data, j, self._LWA)  # (6, nv)
        if along:
            assert n is not None  # returned above otherwise
            n0, n1, n2 = n
            xdot = self.opts.admittance * (n0 * fx + n1 * fy + n2 * fz)  # c n^T f_e, m/s
            kern = self._k
            if kern is not None:
                row = np.empty((1, J.shape[1]))  # (1, nv)
                kern.push_row(J, *r, n0, n1, n2, row)
                return TaskTerm(row, np.array([xdot]))
            return TaskTerm(push_row(J, r, n), np.array([xdot]))
        J_c = point_jacobian_rows(J, r)  # (3, nv) v_p = v_o + w x r = (Jv - [r]_x Jw) qd
        return TaskTerm(J_c, self.opts.admittance * f_e)

    def _make_core(self) -> Any:
        """``kinteach.native``'s ``TTCCore`` on this controller's Data, or None.

        The core computes steps 3-5 of the module docstring (the tasks, the stacks, the blend,
        the speed limit, the servo) in one call, reading the Jacobian and the poses from views into
        ``ctx.data``. It needs the measured-state feedback (the default) and a Data whose
        Jacobian has one column per joint velocity (not justin19's mimic-extended one);
        otherwise the Python laws below run (they are the reference: ``tests/native``).
        """
        k = self._k
        model, data = self.ctx.model, self.ctx.data
        nv = self.nv
        if k is None or not hasattr(k, "TTCCore") or self._commanded:
            return None
        if tuple(data.J.shape) != (6, nv) or model.nq != nv:  # (q and qdot sized alike)
            return None
        servo = self.servo
        if servo._kernel is None or tuple(data.M.shape) != (nv, nv):
            return None

        def mask(joint: int) -> np.ndarray:  # (nv,) 1 for the dofs that move the joint
            m = np.zeros(nv)
            for s in model.supports[joint]:
                if s > 0:
                    m[model.idx_vs[s] : model.idx_vs[s] + model.nvs[s]] = 1.0
            return m

        oMf, oMi = data.oMf, data.oMi
        ee_joint = model.frames[self.fid].parentJoint
        ns = None
        if self.ns is not None:
            ns_fid = self.ns[1]
            ns = (oMf[ns_fid].translation, mask(model.frames[ns_fid].parentJoint),
                  *self._ns_tables)  # fmt: skip
        joints = (None,) + tuple(
            (oMi[j].translation, oMi[j].rotation, mask(j)) for j in range(1, model.njoints)
        )
        code = {T_EE: 0, T_IC: 1, T_NS: 2, T_EE_P: 3, T_EE_R: 4}
        opts = self.opts
        gains = (
            opts.position_gain,
            opts.orientation_gain,
            self._e_max2,
            opts.admittance,
            DEFAULT_DAMPING,
            DEFAULT_RANK_TOL,
            DIRECTION_MIN_N,
        )
        core = k.TTCCore(
            data.J,
            (oMf[self.fid].translation, oMf[self.fid].rotation),
            self.R0,
            mask(ee_joint),
            ns,
            joints,
            tuple(tuple(code[n] for n in d) for d in self.stacks),
            self._along,
            gains,
            self.v_max,
        )
        core.servo(data.g, data.M, servo.Kp, servo.Kd, servo.q_min, servo.q_max, self.ctx.dt,
                   self._ff, LIMIT_BRAKE_S)  # fmt: skip
        return core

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
            self.transitions.append(
                {"t": round(t, 6), "from": self.names[self._index], "to": self.names[index],
                 "force_n": round(self.rule.filtered_force, 4)}
            )  # fmt: skip
            self._index = index
            self._held = 0
        self._steps_in[index] += 1
        # eq. 2; once a target has been held for SETTLED_S the weights equal e_target to
        # rounding, and stepping them changes nothing: skip it
        self._held += 1
        if self._held <= self._settled_steps:
            return self.ttc.step_active(index, ACTIVE_WEIGHT)
        return self._onehot[index], self._single[index]

    def _step_core(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``step`` with the tasks, stacks, blend, speed limit and servo in ``TTCCore``."""
        core = self._core
        est = getattr(self.ctx.estimator, "last", None)
        if est is not None and est.link is not None:
            f = core.contact(self._joint_of_link(est.link), est.point, est.f_e)
        else:
            f = core.contact(-1, None, None)
        raw = self.rule.step(f)
        touch = self.touch
        if self._adapted:
            p_meas = self.ctx.data.oMf[self.fid].translation.tolist()
            # by touch, a touch ends as the hand lets go: the rule's release time is not waited
            touched = raw > 0 and not self.rule.releasing
            p_ref, v_ref = touch.step(t, p_meas, touched)
            index = 2 if (touched and touch.waiting) else (0 if self.rule.releasing else raw)
        else:  # the reference is the primitive's: the frame's position is not needed
            p_ref, v_ref = touch.step(t, None, raw > 0)  # type: ignore[arg-type]
            index = raw
        w, active = self._definition(t, index)
        self._p_ref = p_ref
        k_ns = 0
        ns = self.ns
        if ns is not None:
            k_ns = int(touch.primitive_time(t) * self._inv_dt + 0.5)
            self._ns_k = k_ns
        if self._adapted:
            self._add_error(self.frame, p_meas, p_ref)
            if ns is not None:
                r = ns[2][k_ns if k_ns < ns[4] else ns[4]]
                self._add_error(ns[0], self.ctx.data.oMf[ns[1]].translation.tolist(), r)
        nv = self.nv
        qdot, tau, q_next = np.empty(nv), np.empty(nv), np.empty(nv)  # rad/s, Nm, rad
        servo = self.servo  # step 5 in the same call: the servo's law, + M(q) qddot_d
        bound = core.step(w, active, p_ref, v_ref, k_ns, qdot, q, qd, servo.q_d, self._qdot, tau,
                          q_next)  # fmt: skip
        servo.advance(qdot, q_next)
        self._qdot = qdot
        if self.opts.record:
            self._record(t, w, qdot, bound)
        return tau

    def _record(self, t: float, w: np.ndarray, qdot: np.ndarray, bound: float) -> None:
        tr = self.trace
        tr["t"].append(t)
        tr["w"].append(np.array(w))
        tr["qdot_norm"].append(float(np.linalg.norm(qdot)))
        tr["bound"].append(bound)
        tr["qdot"].append(qdot.copy())

    def _servo_torque(
        self, t: float, q: np.ndarray, qd: np.ndarray, qdot: np.ndarray
    ) -> np.ndarray:
        """Step 5: ``qdot`` through the joint servo (+ ``M(q) qddot_d``), torque (nv,) [Nm]."""
        self.servo.command(qdot)
        tau = self.servo.step(t, q, qd)
        if self._ff:  # + M(q) qddot_d, qddot_d by the backward difference; M's upper triangle
            kern = self._k
            if kern is not None:  # in place into the servo's fresh torque
                kern.symv_add(tau, self._inv_dt, self.ctx.data.M, qdot, self._qdot)
            else:
                tau = tau + _symv(self._inv_dt, self.ctx.data.M, qdot - self._qdot, lower=0)
        self._qdot = qdot
        return tau

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Commanded torque (nv,) [Nm]: TTC's blended qdot through the joint servo."""
        if self._core is not None:
            return self._step_core(t, q, qd)
        pin, data, model, opts = self._pin, self.ctx.data, self.ctx.model, self.opts
        est = getattr(self.ctx.estimator, "last", None)
        if est is not None and est.link is not None:
            f_e = est.f_e  # (3,) N, world
            f = math.sqrt(float(f_e @ f_e))
            self._contact_point(est)
        else:
            f_e, f = None, 0.0
            c = self._contact
            if c is not None and c[2] is not None:  # no new estimate: p - o is stale
                self._contact = (c[0], c[1], None)
        raw = self.rule.step(f)
        p_meas = data.oMf[self.fid].translation.tolist()
        if self._commanded:  # closed-loop IK on the commanded joint reference q_d
            kin = self._kdata
            pin.computeJointJacobians(model, kin, self.servo.q_d)
            pin.updateFramePlacements(model, kin)
        else:
            kin = data
        self._kin = kin
        M = kin.oMf[self.fid]
        p = M.translation.tolist() if self._commanded else p_meas
        touched = raw > 0 and not self.rule.releasing  # by touch: no release time (above)
        p_ref, v_ref = self.touch.step(t, p_meas, touched)
        if self.touch.adapted:
            index = 2 if (touched and self.touch.waiting) else (0 if self.rule.releasing else raw)
        else:
            index = raw
        w, active = self._definition(t, index)
        # T_ee: 6-D, xdot = [v_ref + K_p e_p (clipped); K_o vee(log(R0 R^T))]
        kp = opts.position_gain
        e0, e1, e2 = p_ref[0] - p[0], p_ref[1] - p[1], p_ref[2] - p[2]
        n2 = e0 * e0 + e1 * e1 + e2 * e2
        if n2 > self._e_max2:
            k = math.sqrt(self._e_max2 / n2)
            e0, e1, e2 = k * e0, k * e1, k * e2
        kern = self._k
        if kern is not None:
            kern.log3_of_product(self.R0, M.rotation, self._w_rot)
            w_rot = self._w_rot.tolist()  # vee(log(R0 R^T)), rad
        else:
            w_rot = pin.log3(self.R0 @ M.rotation.T).tolist()  # vee(log(R0 R^T)), rad
        ko = opts.orientation_gain
        xdot_ee = np.array([v_ref[0] + kp * e0, v_ref[1] + kp * e1, v_ref[2] + kp * e2,
                            ko * w_rot[0], ko * w_rot[1], ko * w_rot[2]])  # fmt: skip
        J_ee = pin.getFrameJacobian(model, kin, self.fid, self._LWA)  # (6, nv)
        terms = {T_EE: TaskTerm(J_ee, xdot_ee)}  # [T_ic, T_ee] solves it as one 6-D task
        if self.orientation_lower:  # where it leads: position (3,), then orientation (3,)
            terms[T_EE_P] = TaskTerm(J_ee[:3], xdot_ee[:3])
            terms[T_EE_R] = TaskTerm(J_ee[3:], xdot_ee[3:])
        self._p_ref = p_ref
        if self.touch.adapted:
            self._add_error(self.frame, p_meas, p_ref)
        if self.ns is not None:
            terms[T_NS] = self._ns_term(t)
        if (self._uses_ic[active[0]] if len(active) == 1 else
                any(self._uses_ic[j] for j in active)):  # fmt: skip
            terms[T_IC] = self._ic_term(self._zero3 if f_e is None else f_e)
        if len(active) == 1:
            j = active[0]
            qdot_j = self._solve_one(self.stacks[j], terms)
            wj = w[j]
            qdot = qdot_j if wj == 1.0 else wj * qdot_j  # (nv,) eq. 1 (others < ACTIVE_WEIGHT)
            bound = qdot_j
        else:
            qdots = self._solve(active, terms)  # (l, nv)
            qdot = w @ qdots  # (nv,) eq. 1
            bound = None
        q0_norm = 0.0
        if self._inv_vmax is not None:
            ratio = max(map(abs, (qdot * self._inv_vmax).tolist()))
            if ratio > 1.0:
                qdot, q0_norm = self._speed_limit(
                    qdot,
                    terms,
                    active,
                    qdots if bound is None else None,
                    qdot_j if bound is not None else None,
                )
        qdot = self._brake(qdot)
        if opts.record:
            if bound is None:
                b = max(float(np.linalg.norm(qdots[j])) for j in active)
            else:
                b = float(np.linalg.norm(bound))
            self._record(t, w, qdot, max(b, q0_norm))
        return self._servo_torque(t, q, qd, qdot)

    def _brake(self, qdot: np.ndarray) -> np.ndarray:
        """``qdot`` (nv,) [rad/s] with each joint's speed toward its limit at most the distance
        of ``q_d`` to it over ``LIMIT_BRAKE_S`` (:data:`LIMIT_BRAKE_S`)."""
        servo = self.servo
        q_d, k = servo.q_d, 1.0 / LIMIT_BRAKE_S
        lo = (servo.q_min - q_d) * k  # (nv,) <= 0 inside the limits, rad/s
        hi = (servo.q_max - q_d) * k  # (nv,) >= 0
        if np.any(qdot < lo) or np.any(qdot > hi):
            return np.minimum(np.maximum(qdot, lo), hi)
        return qdot

    def _speed_limit(
        self,
        qdot: np.ndarray,
        terms: Mapping[str, TaskTerm],
        active: Sequence[int],
        qdots: np.ndarray | None,
        qdot_one: np.ndarray | None,
    ) -> tuple[np.ndarray, float]:
        """``qdot`` within the joint speed limits, the primitives' tasks kept first.

        ``qdot^0`` is the free-motion definition's solution (``[T_ee]`` or ``[T_ee, T_ns]``).
        The part beyond it, ``delta = qdot - qdot^0`` (what the teacher's task adds), is scaled
        by the largest ``alpha`` in [0, 1] that keeps every joint within ``v_max``; only if
        ``qdot^0`` alone exceeds them is the result scaled uniformly. ``qdot^0 + alpha delta``
        is again a convex combination of the ``qdot^j`` (weights ``1 - alpha + alpha w_0`` and
        ``alpha w_j``), so Theorem 1's bound holds with ``qdot^0`` among them.

        With the orientation below the position, ``qdot^0`` beyond the limits yields its
        orientation first: from the position level's solution ``qdot^p`` (``[T_ee.p]``), the
        orientation's part ``qdot^0 - qdot^p`` is scaled by the largest ``beta`` in [0, 1]
        that keeps every joint within ``v_max`` (a fast path that the wrist cannot also keep
        level is followed, turning the frame); only if ``qdot^p`` alone exceeds them is it
        scaled uniformly. ``qdot^p + beta (qdot^0 - qdot^p)`` is a convex combination of the
        two, so the bound holds with ``qdot^p`` among them. Returns ``(qdot, max(||qdot^0||,
        ||qdot^p||))``.
        """
        if qdots is not None and 0 in active:
            q0 = qdots[0]
        elif qdot_one is not None and len(active) == 1 and active[0] == 0:
            q0 = qdot_one
        else:
            q0 = self._solve_one(self.stacks[0], terms)
        v, inv_v = self.v_max, self._inv_vmax  # (nv,) each
        assert v is not None and inv_v is not None  # called only with the robot's speed limits
        delta = qdot - q0  # (nv,)
        alpha = 1.0
        inside = bool(np.all(np.abs(q0) <= v))
        if inside:
            nz = np.abs(delta) > 1e-12
            if nz.any():
                hi = (np.copysign(v[nz], delta[nz]) - q0[nz]) / delta[nz]  # >= 0
                alpha = min(1.0, float(hi.min()))
        else:
            alpha = 0.0
        out = q0 + alpha * delta
        bound = float(np.linalg.norm(q0))
        if not inside and self.orientation_lower:  # the orientation yields first
            qp = self._solve_one(self.stacks[0][:1], terms)  # [T_ee.p]
            out = qp
            if np.all(np.abs(qp) <= v):
                d = q0 - qp  # (nv,) the orientation's part
                nz = np.abs(d) > 1e-12
                if nz.any():
                    hi = (np.copysign(v[nz], d[nz]) - qp[nz]) / d[nz]  # >= 0
                    out = qp + min(1.0, float(hi.min())) * d
            bound = max(bound, float(np.linalg.norm(qp)))
        ratio = max(map(abs, (out * inv_v).tolist()))
        if ratio > 1.0:
            out = out / ratio
        return out, bound

    def _ns_term(self, t: float) -> TaskTerm:
        """``T_ns``: the null-space frame's position, ``v_ref + K_p e`` (clipped), 3-D."""
        assert self.ns is not None  # called only with a null-space frame
        ns_frame, ns_fid, Pn, Vn, kend = self.ns
        k = int(self.touch.primitive_time(t) * self._inv_dt + 0.5)
        k = k if k < kend else kend
        data = self._kin
        pn = data.oMf[ns_fid].translation.tolist()
        r, v = Pn[k], (Vn[k] if k < kend else (0.0, 0.0, 0.0))
        e0, e1, e2 = r[0] - pn[0], r[1] - pn[1], r[2] - pn[2]
        n2 = e0 * e0 + e1 * e1 + e2 * e2
        if n2 > self._e_max2:
            s = math.sqrt(self._e_max2 / n2)
            e0, e1, e2 = s * e0, s * e1, s * e2
        kp = self.opts.position_gain
        J = self._pin.getFrameJacobian(self.ctx.model, data, ns_fid, self._LWA)[:3]  # (3, nv)
        self._ns_ref = r
        if self.touch.adapted:
            self._add_error(ns_frame, self.ctx.data.oMf[ns_fid].translation.tolist(), r)
        return TaskTerm(J, np.array([v[0] + kp * e0, v[1] + kp * e1, v[2] + kp * e2]))

    def _solve_one(self, names: tuple[str, ...], terms: Mapping[str, TaskTerm]) -> np.ndarray:
        """``qdot^j`` of one definition (prioritized IK; its fast paths, ``self._memo``; with the
        C kernels the same recursion in one call)."""
        solve = self._stack_solve
        if solve is not None:
            qdot = np.empty(self.nv)  # (nv,)
            solve(tuple(terms[n] for n in names), DEFAULT_DAMPING, DEFAULT_RANK_TOL, qdot)
            return qdot
        last = len(names) - 1
        memo = self._memo
        qdot, N = prioritized_step(
            terms[names[0]], None, None, self.nv, project=last > 0, memo=memo, key=names[:1]
        )
        for k in range(1, last + 1):
            qdot, N = prioritized_step(
                terms[names[k]], qdot, N, self.nv, project=k < last, memo=memo, key=names[: k + 1]
            )
        return self._zero_nv if qdot is None else qdot

    def _solve(self, active: Sequence[int], terms: Mapping[str, TaskTerm]) -> np.ndarray:
        """``qdot^j`` (l, nv) of the active definitions; shared prefixes solved once."""
        qdots = np.zeros((len(self.definitions), self.nv))
        solve = self._stack_solve
        if solve is not None:  # each stack in C (sharing a prefix saves less than a call)
            for j in active:
                solve(tuple(terms[n] for n in self.stacks[j]), DEFAULT_DAMPING,
                      DEFAULT_RANK_TOL, qdots[j])  # fmt: skip
            return qdots
        solved: dict[tuple[str, ...], tuple[Any, Any]] = {(): (None, None)}
        for j in active:
            names = self.stacks[j]
            known = len(names)
            while names[:known] not in solved:
                known -= 1
            qdot, N = solved[names[:known]]
            for k in range(known, len(names)):
                prefix = names[: k + 1]
                project = prefix in self._extended
                qdot, N = prioritized_step(
                    terms[names[k]], qdot, N, self.nv, project=project, memo=self._memo, key=prefix
                )
                solved[prefix] = (qdot, N)
            if qdot is not None:
                qdots[j] = qdot
        return qdots

    def _add_error(self, frame: str, p: list[float], r: list[float]) -> None:
        e2 = (p[0] - r[0]) ** 2 + (p[1] - r[1]) ** 2 + (p[2] - r[2]) ** 2
        acc = self._err[frame]
        acc[0] += 1
        acc[1] += e2
        if e2 > acc[2]:
            acc[2] = e2
        acc[3] = (p[0], p[1], p[2])

    def telemetry(self) -> Mapping[str, Any]:
        """``ttc_definition`` (the rule's target), ``ttc_weights`` (l,), ``ref`` {frame:
        (p_ref (3,) m, R_ref (3, 3) | None)} for the EE and the null-space frame, ``q_ref``,
        ``qdot_cmd`` (nv,) rad/s, ``ttc_force_n`` (the filtered force norm)."""
        ref: dict[str, tuple[Sequence[float], np.ndarray | None]] = {
            self.frame: (self._p_ref, self.R0)
        }
        if self.ns is not None and self._core is not None:  # the row the core used
            ref[self.ns[0]] = (self.ns[2][min(self._ns_k, self.ns[4])], None)
        elif self.ns is not None and self._ns_ref is not None:
            ref[self.ns[0]] = (self._ns_ref, None)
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
        dt = self.ctx.dt
        out: dict[str, Any] = {
            "ttc": {
                "definitions": list(self.names),
                "transitions": list(self.transitions),
                "time_in_definition_s": {
                    n: round(c * dt, 6) for n, c in zip(self.names, self._steps_in, strict=True)
                },
                "f_i": self.opts.f_i,
                "f_s": self.opts.f_s,
                "c": self.opts.admittance,
                "interaction": self.opts.interaction,
                "orientation": "lower" if self.orientation_lower else "pose",
                "order_s": self.opts.ttc_order,
                "settling_time_s": self.opts.ttc_settling,
                "nullspace_frame": None if self.ns is None else self.ns[0],
                "final_weights": [round(float(x), 9) for x in self.ttc.weights],
                "touch": self.touch.as_dict(),
            }
        }
        if self.touch.adapted:
            # replaces the loop's errors, which are against the unadapted primitive
            out["frames"] = {
                name: {
                    "error_max_m": round(math.sqrt(acc[2]), 7),
                    "error_rms_m": round(math.sqrt(acc[1] / acc[0]), 7) if acc[0] else 0.0,
                    "final": [round(v, 7) for v in acc[3]],
                }
                for name, acc in self._err.items()
            }
        return out


def build(ctx: Any, refs: Any, options: Mapping[str, Any]) -> TTCController:
    """The ``ttc`` plugin of ``kinteach.sim.controllers``: a :class:`TTCController`."""
    opts = options if isinstance(options, TTCOptions) else TTCOptions.from_mapping(options)
    return TTCController(ctx, refs, opts)
