"""The tasks of Task Transition Control and their definitions (stacks).

Tasks ([Saveriano2015] IV-B), each a :class:`~kinteach.control.prioritized.TaskTerm`
``(J, xdot)`` built here:

- ``T_ee`` (:func:`ee_task`): the end-effector primitive, position from the primitive's reference
  and orientation held, 6-D with proportional feedback on the tracking error.
- ``T_ic`` (:func:`interaction_task`): interaction (admittance) ``xdot_ic = c f_e`` ([Saveriano2015]
  eq. 6, ``c = 0.005 m/(N s)``) on the contact point's (3, nv) Jacobian (the 3-D reading; the
  TTC controller's default reads it along the push, 1-D: ``kinteach.control.ttc_controller``).
- ``T_elbow`` (:func:`position_task`): a null-space primitive (elbow position, 3-D), same feedback.

Definitions are ordered stacks of task names (first = highest priority). Table I of
[Saveriano2015] gives ``T1 = [T_ee]``, ``T2 = [T_ee, T_ic]``, ``T3 = [T_ic, T_ee]``
(:data:`DEFINITIONS`). With a null-space primitive (:data:`DEFINITIONS_NULLSPACE`, the order
``kinteach.control.ttc_controller`` runs, where the task is called ``T_ns``): ``[T_ee, T_elbow]``,
``[T_ee, T_ic, T_elbow]``, ``[T_ic, T_ee, T_elbow]``. The weak push sits *above* the elbow
primitive: on the 7-DoF LWR the 6-D ``T_ee`` leaves one direction (the elbow's self-motion) and
a 3-D ``T_elbow`` takes all of it, so a ``T_ic`` below both would get nothing and a weak push
could never reshape the elbow motion, which null-space teaching needs ([Saveriano2015] V-A.2).
The elbow primitive takes over again when the touch ends; a strong push overrides both. The
same index (0, 1, 2) of :class:`~kinteach.control.transition.TransitionRule` selects the
definition in either list.

Jacobians are world-aligned (Pinocchio ``LOCAL_WORLD_ALIGNED``): rows ``[v; omega]``, linear
velocity of the frame origin and angular velocity, both in world coordinates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from kinteach.control.orientation import orientation_error
from kinteach.control.prioritized import (
    DEFAULT_DAMPING,
    CholeskyMemo,
    TaskTerm,
    prioritized_step,
)

T_EE = "T_ee"
T_IC = "T_ic"
T_ELBOW = "T_elbow"

DEFINITIONS: tuple[tuple[str, ...], ...] = ((T_EE,), (T_EE, T_IC), (T_IC, T_EE))
"""[Saveriano2015] Table I: index 0 free motion, 1 weak push, 2 strong push."""

DEFINITIONS_NULLSPACE: tuple[tuple[str, ...], ...] = (
    (T_EE, T_ELBOW),
    (T_EE, T_IC, T_ELBOW),
    (T_IC, T_EE, T_ELBOW),
)
"""Table I with a null-space (elbow) primitive below ``T_ee`` and, for a weak push, below
``T_ic`` (the module docstring says why); same indices as DEFINITIONS. The TTC controller's
``DEFINITIONS_TEACH`` in this order."""

ADMITTANCE_GAIN = 0.005
"""``c`` of [Saveriano2015] eq. 6, in m/(N s): 10 N of push moves the contact point 5 cm/s."""

POSITION_GAIN = 20.0
"""``K_p`` of the position feedback, 1/s: a tracking error decays with a 50 ms time constant,
slow enough against a 1 kHz loop (``K_p dt = 0.02``) and fast against the primitive's motion."""

ORIENTATION_GAIN = 20.0
"""``K_o`` of the orientation feedback, 1/s (same time constant as the position)."""


def definitions_for(nullspace: bool) -> tuple[tuple[str, ...], ...]:
    """The three Table I definitions, with ``T_elbow`` when a null-space primitive runs."""
    return DEFINITIONS_NULLSPACE if nullspace else DEFINITIONS


def interaction_task(J_c: np.ndarray, f_e: np.ndarray, c: float = ADMITTANCE_GAIN) -> TaskTerm:
    """``T_ic``: admittance ``xdot_ic = c f_e`` ([Saveriano2015] eq. 6).

    Args:
        J_c: (3, nv) translational Jacobian of the contact point (world-aligned).
        f_e: (3,) estimated external force at the contact point, N, world frame.
        c: admittance gain, m/(N s).
    """
    return TaskTerm(J_c, c * f_e)


def position_task(
    J: np.ndarray,
    p: np.ndarray,
    p_ref: np.ndarray,
    v_ref: np.ndarray | None = None,
    *,
    gain: float = POSITION_GAIN,
) -> TaskTerm:
    """A 3-D position task ``xdot = v_ref + K_p (p_ref - p)`` (e.g. ``T_elbow``).

    Args:
        J: (3, nv) or (6, nv) Jacobian of the frame (only its first three rows are used).
        p: (3,) current position, m. p_ref: (3,) reference, m. v_ref: (3,) reference velocity,
            m/s (None: 0).
        gain: ``K_p``, 1/s.
    """
    xdot = gain * (p_ref - p)  # (3,)
    if v_ref is not None:
        xdot = xdot + v_ref
    return TaskTerm(J[:3], xdot)


def ee_task(
    J: np.ndarray,
    p: np.ndarray,
    R: np.ndarray,
    p_ref: np.ndarray,
    R_ref: np.ndarray,
    v_ref: np.ndarray | None = None,
    omega_ref: np.ndarray | None = None,
    *,
    gain_pos: float = POSITION_GAIN,
    gain_rot: float = ORIENTATION_GAIN,
) -> TaskTerm:
    """``T_ee``: 6-D pose task with proportional feedback on the tracking error.

    ``xdot = [v_ref + K_p (p_ref - p); omega_ref + K_o vee(log(R_ref R^T))]``: the position
    follows the primitive, the orientation ``R_ref`` is held (``omega_ref = 0``) as in
    [Saveriano2015] IV-B.

    Args:
        J: (6, nv) world-aligned frame Jacobian, rows ``[v; omega]``.
        p: (3,) frame position, m. R: (3, 3) frame rotation (world from frame).
        p_ref: (3,) reference position, m. R_ref: (3, 3) reference rotation.
        v_ref: (3,) reference velocity, m/s (None: 0). omega_ref: (3,) reference angular
            velocity, rad/s, world frame (None: 0).
        gain_pos: ``K_p``, 1/s. gain_rot: ``K_o``, 1/s.
    """
    xdot = np.empty(6)  # (6,)
    xdot[:3] = gain_pos * (p_ref - p)
    xdot[3:] = gain_rot * orientation_error(R, R_ref)
    if v_ref is not None:
        xdot[:3] += v_ref
    if omega_ref is not None:
        xdot[3:] += omega_ref
    return TaskTerm(J, xdot)


def definition_velocities(
    definitions: Sequence[tuple[str, ...]],
    terms: Mapping[str, TaskTerm],
    nv: int,
    *,
    active: Sequence[int] | None = None,
    damping: float = DEFAULT_DAMPING,
    memo: CholeskyMemo | None = None,
) -> np.ndarray:
    """``qdot^j`` of every definition by prioritized IK, stacked (l, nv).

    Each row equals ``prioritized_velocity`` of that definition's stack; a shared prefix is
    solved once.

    Args:
        definitions: the l task stacks (names, highest priority first).
        terms: the TaskTerm of every task name an active definition uses.
        nv: number of joint velocities.
        active: indices of the definitions to solve (the others' rows are left 0, e.g. those
            whose TTC weight is exactly 0); None solves all.
        damping: ``lambda`` of the damped inverse.
        memo: remembers the levels (keyed by their stack prefix) where the Cholesky path
            declined, across calls (``kinteach.control.prioritized.CholeskyMemo``; cost only).

    Raises:
        KeyError: an active definition names a task that ``terms`` lacks (lists the available).
    """
    qdots = np.zeros((len(definitions), nv))  # (l, nv)
    todo = list(range(len(definitions))) if active is None else list(active)
    for j in todo:
        missing = [n for n in definitions[j] if n not in terms]
        if missing:
            have = sorted(terms)
            raise KeyError(
                f"task definition {definitions[j]} needs {missing}; available tasks: {have}"
            )
    # Definitions sharing a prefix ([T_ee] and [T_ee, T_ic]) share its solution and projector.
    extended = {tuple(definitions[j][:k]) for j in todo for k in range(1, len(definitions[j]))}
    solved: dict[tuple[str, ...], tuple[np.ndarray | None, np.ndarray | None]] = {(): (None, None)}
    for j in todo:
        names = tuple(definitions[j])
        known = len(names)
        while names[:known] not in solved:
            known -= 1
        qdot, N = solved[names[:known]]
        for k in range(known, len(names)):
            prefix = names[: k + 1]
            qdot, N = prioritized_step(
                terms[names[k]], qdot, N, nv, damping=damping, project=prefix in extended,
                memo=memo, key=prefix,
            )  # fmt: skip
            solved[prefix] = (qdot, N)
        if qdot is not None:
            qdots[j] = qdot
    return qdots
