"""Robot descriptions: URDF + robot.toml -> Pinocchio model, MuJoCo model, semantic frames.

``load_robot("lwr4")`` (a named robot of example-robot-data such as "panda", or a path to any URDF
built from primitive shapes or STL/OBJ/DAE meshes)
returns a ``Robot``; ``robot.pinocchio()`` and ``robot.mujoco(obstacles)`` build fresh models
with the same kinematics, inertias, armature and damping. q, qd and tau are always in
``robot.joint_names`` order (Pinocchio's), mapped by name into MuJoCo.

Notation
--------
q, qd, tau   joint positions (rad), velocities (rad/s), torques (N m), (nq,)
T_a_b        pose of frame b in frame a, (4, 4)
M, g         joint-space mass matrix (nq, nq) incl. armature, gravity torque (nq,)

Passive joints (URDF ``<mimic>``, e.g. justin19's levelling torso joint) own no coordinate: q
holds the actuated joints only; ``MujocoRobot.coupling()`` and ``Robot.dynamics()`` give G with
qd_mj = G qd. On such a robot use ``Robot.dynamics()`` for M, C and computeAllTerms (Pinocchio
4.1's crba is wrong and computeCoriolisMatrix hangs on mimic joints).

Heavy libraries (pinocchio, mujoco) are imported only inside the functions that use them.
"""

from kinteach.robot.dynamics import CoupledDynamics, coupled_dynamics
from kinteach.robot.mujoco_model import MujocoRobot, Obstacle
from kinteach.robot.robot import Robot, available_robots, load_robot

__all__ = [
    "CoupledDynamics",
    "MujocoRobot",
    "Obstacle",
    "Robot",
    "available_robots",
    "coupled_dynamics",
    "load_robot",
]
