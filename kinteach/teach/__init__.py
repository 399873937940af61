"""Teach scripts: scripted forces and guiding hands that act on the simulated robot.

A teach script (TOML, docs/design.md 3.4) lists ``[[force]]`` entries (a force profile along a fixed
direction, optionally low-passed) and ``[[guide]]`` entries (a teacher's hand: a spring-damper
toward a target). ``load_teach_script`` validates it; ``Teacher(script, dt).forces(t, points)``
gives the forces of one control step.

Notation
--------
====== ============================================================== =========
symbol meaning                                                        unit
====== ============================================================== =========
m(t)   unfiltered force magnitude profile (step, ramp, pulse)         N
F      profile amplitude (``magnitude``)                              N
u      unit direction of a scripted force, world frame                -
w      filter pole, w = 2 pi cutoff_hz                                rad/s
K, D   guide stiffness and damping                                    N/m, N s/m
F_max  guide force bound (``max_force``)                              N
x_d    guide target (world point, or reference + offset)              m
E, s   escalated firmness and its scale s = 1 + E / F_max             N, -
====== ============================================================== =========

References: [Lee2011] VI (the 55 N step through a 1 Hz second-order filter), [Saveriano2015] II
(the teacher increases the applied force when the robot does not follow).
"""

from kinteach.teach.profile import FilterSpec, ForceProfile, LowPassFilter, step_response
from kinteach.teach.script import (
    FORCE_BOUND,
    STIFFNESS_BOUND,
    ForceSpec,
    GuideSpec,
    TeachScript,
    load_teach_script,
)
from kinteach.teach.teacher import AppliedForce, Teacher

__all__ = [
    "FORCE_BOUND",
    "STIFFNESS_BOUND",
    "AppliedForce",
    "FilterSpec",
    "ForceProfile",
    "ForceSpec",
    "GuideSpec",
    "LowPassFilter",
    "TeachScript",
    "Teacher",
    "load_teach_script",
    "step_response",
]
