"""The simplified floating-base simulation that marker control drives ([Lee2011] Sec. III).

Built with ``mujoco.MjSpec`` from the robot's parsed URDF (``Robot.urdf``), not from the robot's
control model: one body per link, the URDF inertials, a free joint on the root link (the
floating base), no geoms and no actuators (nothing collides; only the marker springs, a weak
posture spring and joint damping act), gravity off (the springs need not hold the robot up, so
there is no sag in steady state), joint limits kept (a retargeted motion stays within them),
``implicitfast`` integration (joint damping is integrated implicitly). A site ``marker:<name>`` sits
at each mapped robot point and a site per link at its origin. ``<mimic>`` joints are held to their
leader by a joint equality constraint and set exactly in ``set_joints``.

Simplification: the root link's inertial (justin19: the 40 kg mobile-base pedestal, not part of
the upper body) is replaced by a light body, ``BASE_MASS`` kg, so the floating base follows the
pelvis spring quickly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from kinteach.robot.mujoco_model import quat_of, set_inertial

if TYPE_CHECKING:
    import mujoco

    from kinteach.robot import Robot

BASE_MASS = 5.0  # kg, the floating base link of the simplified model
BASE_INERTIA = 0.05  # kg m^2, about each axis
BASE_DAMPING = 2.0  # N s/m and N m s/rad on the 6 free-joint DoFs
MIN_TIMESTEP = 1e-5  # s


@dataclass(frozen=True)
class FloatingModel:
    """A compiled floating-base model and the maps into it.

    Attributes:
        model: the MjModel (gravity off, free joint on ``base_link``).
        joint_names: actuated joints in kinteach's (Pinocchio) order.
        qpos_index, dof_index: (nq,) qpos / dof address of each actuated joint.
        mimic: (qpos address, leader index in q, multiplier, offset) per mimic joint.
        base_link: the root link; its free joint has qpos 0..7 (pos, quat wxyz), dofs 0..6.
        marker_site: marker name -> site id of its robot point.
        link_site: link -> site id at the link origin.
    """

    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    qpos_index: np.ndarray
    dof_index: np.ndarray
    mimic: tuple[tuple[int, int, float, float], ...]
    base_link: str
    marker_site: Mapping[str, int]
    link_site: Mapping[str, int]

    def set_joints(
        self, data: mujoco.MjData, q: np.ndarray, base_pos: np.ndarray, base_quat: np.ndarray
    ) -> None:
        """Write joint angles (rad, kinteach order) and the base pose (m, wxyz) into ``data``,
        zero velocities, and run the kinematics."""
        import mujoco

        data.qpos[:3] = base_pos
        data.qpos[3:7] = base_quat
        data.qpos[self.qpos_index] = q
        for qa, i, mult, off in self.mimic:
            data.qpos[qa] = mult * q[i] + off
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, data)

    def joints(self, data: mujoco.MjData) -> np.ndarray:
        """(nq,) joint angles in kinteach's order, a copy."""
        return data.qpos[self.qpos_index].copy()


def build_floating_model(
    robot: Robot,
    points: Mapping[str, tuple[str, Sequence[float]]],
    joint_damping: float,
    timestep: float = 1e-3,
) -> FloatingModel:
    """Compile the simplified floating-base model of ``robot``.

    Args:
        robot: a loaded robot.
        points: marker name -> (URDF link, offset (3,) m in the link frame): the robot points
            the springs pull.
        joint_damping: viscous damping on every joint, N m s/rad.
        timestep: integration step, s.
    """
    import mujoco

    urdf = robot.urdf
    spec = mujoco.MjSpec()
    spec.modelname = f"{robot.name}_floating"
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.degree = False
    spec.option.timestep = timestep
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    by_link: dict[str, list[tuple[str, Sequence[float]]]] = {}
    for name, (link, offset) in points.items():
        by_link.setdefault(link, []).append((name, offset))

    def add_link(parent_body, name: str, T_parent_link: np.ndarray, joint) -> None:
        body = parent_body.add_body()
        body.name = name
        body.pos = T_parent_link[:3, 3]
        body.quat = quat_of(T_parent_link[:3, :3])
        if joint is None:
            fj = body.add_freejoint()
            fj.name = "floating_base"
            fj.damping = [BASE_DAMPING, 0.0, 0.0]
            body.explicitinertial = True
            body.mass = BASE_MASS
            body.inertia = [BASE_INERTIA] * 3
        else:
            set_inertial(body, urdf.links[name], floor=1e-6)  # no zero moments
        if joint is not None and joint.type != "fixed":
            jt = body.add_joint()
            jt.name = joint.name
            slide = joint.type == "prismatic"
            jt.type = mujoco.mjtJoint.mjJNT_SLIDE if slide else mujoco.mjtJoint.mjJNT_HINGE
            jt.axis = joint.axis
            if np.isfinite(joint.lower) and np.isfinite(joint.upper):
                jt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                jt.range = [joint.lower, joint.upper]
            else:
                jt.limited = mujoco.mjtLimited.mjLIMITED_FALSE
            jt.damping = [float(joint_damping), 0.0, 0.0]
            jt.armature = 1e-3
        site = body.add_site()
        site.name = f"link:{name}"
        for marker, offset in by_link.get(name, []):
            s = body.add_site()
            s.name, s.pos = f"marker:{marker}", np.asarray(offset, dtype=float)
        for j in urdf.child_joints(name):
            add_link(body, j.child, j.T_parent_joint, j)

    add_link(spec.worldbody, urdf.root, np.eye(4), None)
    for j in urdf.moving_joints():
        if j.mimic is not None:
            eq = spec.add_equality()
            eq.name = f"mimic_{j.name}"
            eq.type = mujoco.mjtEq.mjEQ_JOINT
            eq.objtype = mujoco.mjtObj.mjOBJ_JOINT
            eq.name1, eq.name2 = j.name, j.mimic.joint
            data = np.zeros(len(eq.data))
            data[:2] = [j.mimic.offset, j.mimic.multiplier]
            eq.data = data
    model = spec.compile()
    return _index(robot, model, points, urdf.root)


def _index(robot: Robot, model, points, root: str) -> FloatingModel:
    import mujoco

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def sid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)

    q_index = {n: i for i, n in enumerate(robot.joint_names)}
    mimic = tuple(
        (
            int(model.jnt_qposadr[jid(j.name)]),
            q_index[j.mimic.joint],
            j.mimic.multiplier,
            j.mimic.offset,
        )
        for j in robot.urdf.moving_joints()
        if j.mimic is not None
    )
    ids = [jid(n) for n in robot.joint_names]
    return FloatingModel(
        model=model,
        joint_names=tuple(robot.joint_names),
        qpos_index=np.array([model.jnt_qposadr[k] for k in ids], dtype=int),
        dof_index=np.array([model.jnt_dofadr[k] for k in ids], dtype=int),
        mimic=mimic,
        base_link=root,
        marker_site={m: sid(f"marker:{m}") for m in points},
        link_site={n: sid(f"link:{n}") for n in robot.urdf.links},
    )
