"""Control: tasks, prioritized IK, Task Transition Control, the refinement tube's impedance.

Pure numpy/scipy (no simulator or Pinocchio import here), sized for a 1 kHz Python loop.

Notation
========
=============  =====================================================================  ============
symbol         meaning                                                                where
=============  =====================================================================  ============
J              task Jacobian (m, nv); frame Jacobians world-aligned, rows [v; omega]  prioritized
N              null-space projector ``N_k = N_{k-1} - pinv(J_k N_{k-1}) J_k N_{k-1}``  prioritized
lambda, eps    damped-inverse damping and singular region ``eps = sqrt(2) lambda``    prioritized
qdot^j         joint velocity of task definition j (prioritized IK)                   tasks
w, w_d         barycentric weights (l,) in the simplex; target ``w_d = e_j``           ttc
k_j, s         gains and order of ``w^(s+1) = -sum k_j w^(j) + k_0 (w_d - w)``        ttc (eq. 2)
f_i, f_s       insertion / switching force thresholds, N (Table I)                    transition
c, f_e         admittance gain m/(N s) and external force N: ``xdot_ic = c f_e``       tasks (eq. 6)
K_p, K_o       position / orientation feedback gains of the tasks, 1/s                tasks
k0, kl         stiffness at the reference and of the tube wall, N/m or Nm/rad         stiffness
Fmax, delta    saturation force (N, Nm) and tube radius (m, rad)                      stiffness
V_s, V_c       scalar potential ``int_0^x f``; frame potential ``V_s(e_t) + V_s(e_r)``  stiffness
s(q, q_d)      stiffness torque ``d/dq sum_i V_c,i`` (nv,)                             stiffness
K              stiffness matrix ``ds/dq`` (Gauss-Newton, symmetric PSD) (nv, nv)      stiffness
D, zeta        damping matrix by double diagonalization and its modal ratio          damping
=============  =====================================================================  ============

References: [Saveriano2015] seed 000 (TTC, Sec. IV); [Lee2011] seed 001 (tube, Sec. V, eqs. 5-10);
[Siciliano1991] recursive prioritized IK; [AlbuSchaeffer2003] double diagonalization.
"""

from typing import TYPE_CHECKING

from kinteach.lazy import lazy_getattr

if TYPE_CHECKING:
    from kinteach.control.damping import CachedDamping, double_diagonalization_damping
    from kinteach.control.orientation import (
        orientation_error,
        rotation_angle_axis,
        rotation_exp,
        rotation_log,
    )
    from kinteach.control.prioritized import (
        TaskTerm,
        nullspace_projector,
        prioritized_step,
        prioritized_velocity,
    )
    from kinteach.control.stiffness import (
        FrameError,
        TubeStiffness,
        tube_potential,
        tube_stiffness_matrix,
        tube_terms,
        tube_torque,
    )
    from kinteach.control.tasks import (
        DEFINITIONS,
        DEFINITIONS_NULLSPACE,
        T_EE,
        T_ELBOW,
        T_IC,
        definition_velocities,
        definitions_for,
        ee_task,
        interaction_task,
        position_task,
    )
    from kinteach.control.transition import TransitionRule
    from kinteach.control.ttc import TaskTransitionController, transition_gains

__all__ = [
    "DEFINITIONS",
    "DEFINITIONS_NULLSPACE",
    "T_EE",
    "T_ELBOW",
    "T_IC",
    "CachedDamping",
    "FrameError",
    "TaskTerm",
    "TaskTransitionController",
    "TransitionRule",
    "TubeStiffness",
    "definition_velocities",
    "definitions_for",
    "double_diagonalization_damping",
    "ee_task",
    "interaction_task",
    "nullspace_projector",
    "orientation_error",
    "position_task",
    "prioritized_step",
    "prioritized_velocity",
    "rotation_angle_axis",
    "rotation_exp",
    "rotation_log",
    "transition_gains",
    "tube_potential",
    "tube_stiffness_matrix",
    "tube_terms",
    "tube_torque",
]


_MODULE_OF = {
    "CachedDamping": "damping",
    "DEFINITIONS": "tasks",
    "DEFINITIONS_NULLSPACE": "tasks",
    "FrameError": "stiffness",
    "T_EE": "tasks",
    "T_ELBOW": "tasks",
    "T_IC": "tasks",
    "TaskTerm": "prioritized",
    "TaskTransitionController": "ttc",
    "TransitionRule": "transition",
    "TubeStiffness": "stiffness",
    "definition_velocities": "tasks",
    "definitions_for": "tasks",
    "double_diagonalization_damping": "damping",
    "ee_task": "tasks",
    "interaction_task": "tasks",
    "nullspace_projector": "prioritized",
    "orientation_error": "orientation",
    "position_task": "tasks",
    "prioritized_step": "prioritized",
    "prioritized_velocity": "prioritized",
    "rotation_angle_axis": "orientation",
    "rotation_exp": "orientation",
    "rotation_log": "orientation",
    "transition_gains": "ttc",
    "tube_potential": "stiffness",
    "tube_stiffness_matrix": "stiffness",
    "tube_terms": "stiffness",
    "tube_torque": "stiffness",
}


# the package's names, imported from their modules on first use: importing one module of the
# package (kinteach.control.reference for an impedance run) does not import the others and the
# scipy parts they need (scipy.linalg, scipy.special: ~0.3 s; docs/DEVELOPING.md, start-up)
__getattr__ = lazy_getattr(__name__, {n: f"{__name__}.{m}" for n, m in _MODULE_OF.items()})
