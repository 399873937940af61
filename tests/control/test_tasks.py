"""Tests of kinteach.control.tasks (T_ee, T_ic, T_elbow builders and the Table I definitions)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinteach.control.orientation import rotation_exp, rotation_log
from kinteach.control.prioritized import TaskTerm, prioritized_velocity
from kinteach.control.tasks import (
    ADMITTANCE_GAIN,
    DEFINITIONS,
    DEFINITIONS_NULLSPACE,
    ORIENTATION_GAIN,
    POSITION_GAIN,
    T_EE,
    T_ELBOW,
    T_IC,
    definition_velocities,
    definitions_for,
    ee_task,
    interaction_task,
    position_task,
)

EXACT = 1e-12  # plain arithmetic
DECAY = 1e-9  # Euler steps of a linear decay: (1 - K dt)^n exactly, up to rounding


def test_definitions_are_table_1() -> None:
    """T1 = [T_ee], T2 = [T_ee, T_ic], T3 = [T_ic, T_ee]; with a null-space primitive T_elbow
    is the last task of each, at the same index, in the TTC controller's order."""
    from kinteach.control.ttc_controller import DEFINITIONS_TEACH, T_NS

    assert DEFINITIONS == ((T_EE,), (T_EE, T_IC), (T_IC, T_EE))
    assert DEFINITIONS_NULLSPACE == ((T_EE, T_ELBOW), (T_EE, T_IC, T_ELBOW), (T_IC, T_EE, T_ELBOW))
    renamed = tuple(tuple(T_ELBOW if n == T_NS else n for n in d) for d in DEFINITIONS_TEACH)
    assert renamed == DEFINITIONS_NULLSPACE
    assert definitions_for(False) is DEFINITIONS and definitions_for(True) is DEFINITIONS_NULLSPACE


def test_interaction_task_is_admittance_eq_6() -> None:
    """xdot_ic = c f_e with c = 0.005 m/(N s): 10 N gives 5 cm/s along the force."""
    J_c = np.arange(21.0).reshape(3, 7)
    task = interaction_task(J_c, np.array([10.0, 0.0, -4.0]))
    assert ADMITTANCE_GAIN == 0.005
    np.testing.assert_allclose(task.xdot, [0.05, 0.0, -0.02], atol=EXACT)
    assert task.J is J_c


def test_ee_task_feedback_decays_exponentially() -> None:
    """On a free-flying frame (J = I), xdot of T_ee closes position and orientation errors at
    the rate K (K_p, K_o): n Euler steps scale both by (1 - K dt)^n, about exp(-K t)."""
    dt, T = 1e-4, 0.1
    p, R = np.array([0.1, -0.2, 0.05]), Rotation.from_rotvec([0.3, -0.2, 0.4]).as_matrix()
    p_ref, R_ref = np.zeros(3), np.eye(3)
    e0_p, e0_r = np.linalg.norm(p - p_ref), np.linalg.norm(rotation_log(R_ref @ R.T))
    n = int(round(T / dt))
    for _ in range(n):
        xdot = ee_task(np.eye(6), p, R, p_ref, R_ref).xdot
        p = p + dt * xdot[:3]
        R = rotation_exp(dt * xdot[3:]) @ R
    assert np.linalg.norm(p - p_ref) == pytest.approx(
        e0_p * (1 - POSITION_GAIN * dt) ** n, rel=DECAY
    )
    e_r = np.linalg.norm(rotation_log(R_ref @ R.T))
    assert e_r == pytest.approx(e0_r * (1 - ORIENTATION_GAIN * dt) ** n, rel=DECAY)


def test_ee_and_position_tasks_add_feedforward() -> None:
    """At zero error xdot is the reference velocity; position_task uses the first 3 rows."""
    J6 = np.arange(42.0).reshape(6, 7)
    v, w = np.array([0.1, 0.2, 0.3]), np.array([-0.1, 0.0, 0.2])
    task = ee_task(J6, np.ones(3), np.eye(3), np.ones(3), np.eye(3), v, w)
    np.testing.assert_allclose(task.xdot, np.concatenate([v, w]), atol=EXACT)
    elbow = position_task(J6, np.zeros(3), np.array([0.01, 0.0, 0.0]), v, gain=10.0)
    np.testing.assert_array_equal(elbow.J, J6[:3])
    np.testing.assert_allclose(elbow.xdot, v + [0.1, 0.0, 0.0], atol=EXACT)


def _terms(rng: np.random.Generator) -> dict[str, TaskTerm]:
    return {
        T_EE: TaskTerm(rng.normal(size=(6, 7)), rng.normal(size=6)),
        T_IC: TaskTerm(rng.normal(size=(3, 7)), rng.normal(size=3)),
        T_ELBOW: TaskTerm(rng.normal(size=(3, 7)), rng.normal(size=3)),
    }


def test_definition_velocities_solve_each_stack() -> None:
    """Row j is prioritized_velocity of definition j's stack; inactive rows are 0."""
    terms = _terms(np.random.default_rng(0))
    Q = definition_velocities(DEFINITIONS_NULLSPACE, terms, 7)
    for j, names in enumerate(DEFINITIONS_NULLSPACE):
        np.testing.assert_allclose(Q[j], prioritized_velocity([terms[n] for n in names], 7))
    only = definition_velocities(DEFINITIONS_NULLSPACE, terms, 7, active=[2])
    np.testing.assert_array_equal(only[:2], 0.0)
    np.testing.assert_allclose(only[2], Q[2])
    # T3 puts the interaction first: the contact point moves at exactly c f_e
    np.testing.assert_allclose(terms[T_IC].J @ Q[2], terms[T_IC].xdot, atol=1e-9)


def test_missing_task_names_the_available_ones() -> None:
    """An active definition whose task has no term raises KeyError listing the available."""
    terms = _terms(np.random.default_rng(1))
    del terms[T_IC]
    with pytest.raises(KeyError, match="available tasks"):
        definition_velocities(DEFINITIONS, terms, 7)
    definition_velocities(DEFINITIONS, terms, 7, active=[0])  # T1 alone needs no T_ic
