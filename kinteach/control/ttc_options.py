"""Options of TTC in the closed loop, and the task definitions they choose among.

:class:`TTCOptions` holds the keys of ``--controller-config`` and ``RunConfig.controller_options``
(validated by :meth:`TTCOptions.from_mapping`, errors naming the key and its allowed values); the
definitions are Table I's of [Saveriano2015] (index = Table I's)::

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
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

from kinteach.control.grasp import TOUCH_MODES
from kinteach.control.tasks import ORIENTATION_GAIN, POSITION_GAIN, T_EE, T_IC
from kinteach.errors import InputError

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
"""Table I with a null-space primitive; ``T_ic`` above ``T_ns`` (the module docstring)."""

FEEDBACKS = ("commanded", "measured")
"""Where the task errors are taken (``TTCOptions.feedback``)."""

INTERACTIONS = ("along_force", "full")
"""Readings of eq. 6 (``TTCOptions.interaction``; ``kinteach.control.ttc_tasks`` says what each
does)."""

_CHOICES = (
    ("feedback", FEEDBACKS),
    ("interaction", INTERACTIONS),
    ("orientation", ORIENTATIONS),
    ("wait_for_touch", TOUCH_MODES),
)  # the options that name one of a few choices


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
            ``xdot_C = c f_e``); see :mod:`kinteach.control.ttc_tasks`.
        feedback: ``measured`` (default: task errors and Jacobians at the measured ``q``, so
            the EE task also corrects the servo's deflection under a push) or ``commanded``
            (at the integrated joint reference ``q_d``: closed-loop IK on the kinematic state
            the servo is commanded, as a kinematic controller over FRI does).
        acceleration_feedforward: add ``M(q) qddot_d`` (the finite difference of the
            commanded ``qdot``) to the servo's torque, as the position controller does.
        orientation: ``auto`` (default), ``lower`` or ``pose`` (:data:`ORIENTATIONS`;
            :mod:`kinteach.control.ttc_controller`).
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
        for key, choices in _CHOICES:
            if key in vals and vals[key] not in choices:
                raise InputError(
                    f"TTC option {key} = {vals[key]!r}: must be one of " + ", ".join(choices),
                    path=path,
                )
        for key in ("latch", "acceleration_feedforward"):
            if key in vals and not isinstance(vals[key], bool):
                raise InputError(
                    f"TTC option {key} = {vals[key]!r}: must be true or false", path=path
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
