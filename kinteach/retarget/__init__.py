"""Observational learning by marker control ([Lee2011] Sec. III, docs/design.md 4.6).

Virtual springs between motion-capture markers and corresponding robot points act on a
simplified simulation of the robot's upper body with a free-floating base (``model``); the
resulting joint motion, and the robot's frames computed from it on its fixed base, is the
observational demonstration (``demo``) that ``kinteach learn`` reads.

Modules: ``markers`` (marker CSV files and their checks), ``mapping`` (marker -> robot point
springs, TOML), ``model`` (the floating-base MuJoCo model), ``simulate`` (the spring law and
the run), ``demo`` (the result as a Demo, CSV and run log), ``stability`` (the linearised step
map of the closed loop).

Notation
--------
========== ====================================================== ===========
symbol     meaning                                                unit
========== ====================================================== ===========
m_i(t)     marker i's position                                    m
p_i(q)     the robot point of marker i (mapping frame + offset)   m
J_i        dp_i/dq over the 6 base DoFs and the joints, (3, nv)   m/rad
K_i, D_i   spring stiffness and damping of marker i               N/m, N s/m
F_i        K_i (m_i - p_i) + D_i (mdot_i - J_i qdot)              N
k_p        posture stiffness towards the home configuration        N m/rad
k_b        base rotation stiffness towards upright                 N m/rad
d_j        joint damping of the simplified model                  N m s/rad
========== ====================================================== ===========

Default gains for justin19 (``mappings/justin19.toml``): K = 5000 / 3000 / 1500 N/m for pelvis /
chest / head and 1500 N/m for elbows and hands ([Lee2011] Table II's position stiffness),
D = 250 / 150 / 60 / 60 N s/m, d_j = 1 N m s/rad, k_p = 0.3 N m/rad, k_b = 200 N m/rad, step 1 ms.
"""

from kinteach.retarget.mapping import MarkerMapping, MarkerSpring, load_mapping
from kinteach.retarget.markers import MARKER_SET, MarkerTrajectory, read_markers, write_markers
from kinteach.retarget.simulate import Retargeted, retarget

__all__ = [
    "MARKER_SET",
    "MarkerMapping",
    "MarkerSpring",
    "MarkerTrajectory",
    "Retargeted",
    "load_mapping",
    "read_markers",
    "retarget",
    "write_markers",
]
