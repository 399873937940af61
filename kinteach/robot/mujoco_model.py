"""The MuJoCo model of a Robot, built with ``mujoco.MjSpec`` from kinteach's own URDF reading.

One body per URDF link (nothing fused, visuals kept), the link's inertial as given (geoms add no
mass: ``inertiafromgeom`` is off, so a link without ``<inertial>`` is massless, as in Pinocchio),
a site named after every link at its origin, one torque motor per actuated joint
(ctrl = joint torque in N m, ctrlrange = the URDF effort limit), armature and damping from
robot.toml, timestep 1 ms by default, gravity -9.81 m/s^2 along z. ``<mimic>`` joints become
passive hinge/slide joints (no motor, armature, damping or limit: as in Pinocchio, where they own
no coordinate) tied to their leader by a joint equality constraint ``q = multiplier q_leader +
offset``. The constraint is soft, as every MuJoCo constraint: its time constant is
``EQ_SOLREF_STEPS`` timesteps, critically damped, so a load on the coupled links moves the passive
joint off the coupling by a small, measured amount (tests/robot/test_coupling.py).

Joints a named robot holds (``Robot.held``: gripper fingers, a hand, below the arm's last
joint) are simulated from ``Robot.sim_urdf``, each driven by a MuJoCo position actuator (a
joint-space PD servo, ``force = kp (q_home - q) - kv qd`` within the URDF effort) holding its
home value; kinteach's state, torques and controllers see only the arm's joints. The gains give
each held joint a ``HELD_HZ`` natural frequency at damping ratio 1 on its own inertia at home
(``M_ii`` of MuJoCo's mass matrix, armature ``HELD_ARMATURE`` included), so a light finger and a
hand's base joint are held alike; the controllers' Pinocchio model has them locked.

Self-collision: link pairs in the same rigid group (joined by fixed joints) or at most two
moving joints apart are excluded (they overlap by construction at shared joints); everything
else collides, with each other and with the obstacles.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from kinteach.errors import InputError

if TYPE_CHECKING:
    import mujoco

    from kinteach.robot.robot import Robot
    from kinteach.robot.urdf import Shape

WORLD_LINK = "world"  # a root link of this name is the world (ROS's fixed-base convention)
EXCLUDE_HOPS = 2  # link pairs at most this many moving joints apart do not collide
OBSTACLE_SHAPES = ("box", "sphere", "cylinder", "capsule")
OBSTACLE_SIZE_LEN = {"box": 3, "sphere": 1, "cylinder": 2, "capsule": 2}
VISUAL_GROUP, COLLISION_GROUP, SITE_GROUP = 2, 3, 4
EQ_SOLREF_STEPS = 2.0  # coupling time constant in timesteps (MuJoCo's stable minimum), ratio 1
EQ_SOLIMP = (0.999, 0.9999, 0.001, 0.5, 2.0)  # near MuJoCo's rigid limit (default 0.9 .. 0.95)
HELD_HZ = 40.0  # natural frequency of a held joint's servo, Hz: sags g / w^2 = 0.16 mm, w dt = 0.25
HELD_ARMATURE = 1e-3  # rotor inertia of a held joint, kg m^2 (kg on a slide): a stable servo


class Obstacle(Protocol):
    """What ``Robot.mujoco`` reads from an obstacle (a scene's ``[[obstacle]]`` entry).

    size: MuJoCo geom size: box half-extents (3,), sphere (r,), cylinder/capsule (r, half-length),
    m. euler: degrees, MuJoCo's default intrinsic xyz sequence (optional, default 0).
    """

    @property
    def name(self) -> str: ...
    @property
    def shape(self) -> str: ...
    @property
    def pos(self) -> Sequence[float]: ...
    @property
    def size(self) -> Sequence[float]: ...


@dataclass(frozen=True)
class MujocoRobot:
    """A compiled MuJoCo model plus the maps from kinteach's (Pinocchio) joint order into it.

    Attributes:
        model: the MjModel.
        qpos_index, dof_index: (nq,) int, qpos / dof address of each actuated joint.
        actuator_index: (nq,) int, the motor of each actuated joint.
        link_body: URDF link -> body id.   link_site: URDF link -> site id at the link origin.
        obstacle_geom: obstacle name -> geom id.
        mimic: (qpos address, dof address, leader index in q, multiplier, offset) per mimic joint.
        held: (qpos address, dof address, actuator id or -1, value) per held joint and per
            mimic follower of one (``Robot.held``): ``set_state`` puts them at their value.
    """

    model: mujoco.MjModel
    qpos_index: np.ndarray
    dof_index: np.ndarray
    actuator_index: np.ndarray
    link_body: Mapping[str, int]
    link_site: Mapping[str, int]
    obstacle_geom: Mapping[str, int]
    mimic: tuple[tuple[int, int, int, float, float], ...] = ()
    held: tuple[tuple[int, int, int, float], ...] = ()

    def set_state(self, data: mujoco.MjData, q: np.ndarray, qd: np.ndarray) -> None:
        """Write q (rad) and qd (rad/s), in kinteach's order, into ``data`` (held joints at
        rest at their value, their servos' setpoints too); then mj_forward."""
        import mujoco

        data.qpos[self.qpos_index] = q
        data.qvel[self.dof_index] = qd
        for qa, da, act, value in self.held:
            data.qpos[qa], data.qvel[da] = value, 0.0
            if act >= 0:
                data.ctrl[act] = value
        for qa, da, i, mult, off in self.mimic:
            data.qpos[qa] = mult * q[i] + off
            data.qvel[da] = mult * qd[i]
        mujoco.mj_forward(self.model, data)

    def get_state(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) in kinteach's order, copies."""
        return data.qpos[self.qpos_index].copy(), data.qvel[self.dof_index].copy()

    def coupling(self) -> np.ndarray:
        """G (nv_mj, nq): MuJoCo joint velocities from kinteach's, qvel = G qd (mimic rows hold
        the multiplier). Projects MuJoCo's dynamics: M = G^T M_mj G, g = G^T qfrc_bias."""
        G = np.zeros((self.model.nv, len(self.dof_index)))  # (nv_mj, nq)
        G[self.dof_index, np.arange(len(self.dof_index))] = 1.0
        for _, da, i, mult, _ in self.mimic:
            G[da, i] += mult
        return G

    def set_torque(self, data: mujoco.MjData, tau: np.ndarray) -> None:
        """Joint torques (N m), kinteach's order, as motor controls (MuJoCo clamps to ctrlrange)."""
        data.ctrl[self.actuator_index] = tau


def quat_of(R: np.ndarray) -> np.ndarray:
    """(4,) MuJoCo quaternion (w, x, y, z) of a rotation matrix."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).reshape(9))
    return q


def _add_shape(spec, body, shape: Shape, name: str, visual: bool) -> None:
    import mujoco

    g = body.add_geom()
    g.name = name
    g.pos = shape.T_link_shape[:3, 3]
    g.quat = quat_of(shape.T_link_shape[:3, :3])
    if shape.kind == "box":
        g.type, g.size = mujoco.mjtGeom.mjGEOM_BOX, np.array(shape.size) / 2
    elif shape.kind == "cylinder":
        g.type, g.size = mujoco.mjtGeom.mjGEOM_CYLINDER, [shape.size[0], shape.size[1] / 2, 0]
    elif shape.kind == "sphere":
        g.type, g.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.size[0], 0, 0]
    else:
        from kinteach.robot.meshes import collision_hull, load_mesh

        if shape.mesh is None:
            raise ValueError(f"geom {name!r}: a {shape.kind!r} shape without a mesh file")
        data = load_mesh(shape.mesh, shape.size)
        if not visual:
            data = collision_hull(data)
        mesh = spec.add_mesh()
        mesh.name = f"{name}_mesh"
        mesh.uservert = data.vertices.ravel()
        mesh.userface = data.faces.ravel()
        # a visual mesh may be an open surface: its "volume" would be meaningless (geoms carry
        # no mass here), so MuJoCo treats every mesh as a shell
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        g.type, g.meshname = mujoco.mjtGeom.mjGEOM_MESH, mesh.name
    g.mass = 0.0
    if visual:
        g.contype, g.conaffinity, g.group = 0, 0, VISUAL_GROUP
        g.rgba = shape.rgba or (0.7, 0.7, 0.7, 1.0)
    else:
        g.contype, g.conaffinity, g.group = 1, 1, COLLISION_GROUP
        g.rgba = (0.5, 0.5, 0.9, 0.4)


def set_inertial(body, link, floor: float = 0.0) -> None:
    """A URDF link's inertial on a MuJoCo spec body: mass, CoM, principal axes and moments
    (each at least ``floor`` [kg m^2]); a link without mass gets none."""
    body.explicitinertial = True
    if link.inertial is None or link.inertial.mass <= 0:
        body.mass, body.inertia = 0.0, [0.0, 0.0, 0.0]
        return
    ine = link.inertial
    R = ine.T_link_com[:3, :3]
    I_link = R @ ine.inertia @ R.T  # (3, 3) about the CoM, link axes
    lam, V = np.linalg.eigh(I_link)
    if np.linalg.det(V) < 0:
        V[:, 2] *= -1
    body.mass = ine.mass
    body.ipos = ine.T_link_com[:3, 3]
    body.iquat = quat_of(V)
    body.inertia = np.maximum(lam, floor)


def _groups(robot: Robot) -> tuple[dict[str, str], dict[str, str | None]]:
    """Rigid group head of every link, and each head's parent head (None at the root)."""
    urdf = robot.urdf
    parent_joint = {j.child: j for j in urdf.joints.values()}
    head: dict[str, str] = {}

    def head_of(link: str) -> str:
        if link not in head:
            j = parent_joint.get(link)
            head[link] = link if j is None or j.type != "fixed" else head_of(j.parent)
        return head[link]

    for link in urdf.links:
        head_of(link)
    up = {
        h: (None if h not in parent_joint else head[parent_joint[h].parent])
        for h in set(head.values())
    }
    return head, up


def _hops(a: str, b: str, up: dict[str, str | None]) -> int:
    path_a = [a]
    while (nxt := up[path_a[-1]]) is not None:
        path_a.append(nxt)
    depth = {h: i for i, h in enumerate(path_a)}
    n, h = 0, b
    while h not in depth:
        nxt = up[h]
        if nxt is None:
            raise ValueError(f"links {a!r} and {b!r} are in different trees")
        h, n = nxt, n + 1
    return n + depth[h]


def build_mujoco(
    robot: Robot, obstacles: Sequence[Obstacle] = (), timestep: float = 0.001
) -> MujocoRobot:
    """Compile ``robot`` plus static ``obstacles`` into a MujocoRobot (see the module docstring)."""
    import mujoco

    if not timestep > 0:
        raise ValueError(f"timestep must be > 0, got {timestep}")
    urdf = robot.sim_urdf if robot.sim_urdf is not None else robot.urdf
    held = dict(robot.held)
    spec = mujoco.MjSpec()
    spec.modelname = robot.name
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.degree = False  # MjSpec's default reads joint ranges in degrees
    spec.option.timestep = timestep
    spec.option.gravity = [0.0, 0.0, -9.81]
    arm = dict(zip(robot.joint_names, robot.armature, strict=True))
    damp = dict(zip(robot.joint_names, robot.damping, strict=True))

    def add_link(parent_body, name: str, T_parent_link: np.ndarray, joint) -> None:
        link = urdf.links[name]
        if joint is None and name == WORLD_LINK:  # a fixed-base URDF's `world` is MuJoCo's world
            body = parent_body
        else:
            body = parent_body.add_body()
            body.name = name
            body.pos = T_parent_link[:3, 3]
            body.quat = quat_of(T_parent_link[:3, :3])
            set_inertial(body, link)
        if joint is not None and joint.type != "fixed":
            jt = body.add_joint()
            jt.name = joint.name
            slide = joint.type == "prismatic"
            jt.type = mujoco.mjtJoint.mjJNT_SLIDE if slide else mujoco.mjtJoint.mjJNT_HINGE
            jt.axis = joint.axis
            if joint.mimic is None and np.isfinite(joint.lower) and np.isfinite(joint.upper):
                jt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                jt.range = [joint.lower, joint.upper]
            else:
                jt.limited = mujoco.mjtLimited.mjLIMITED_FALSE
            jt.armature = float(arm.get(joint.name, HELD_ARMATURE if joint.name in held else 0.0))
            jt.damping = [float(damp.get(joint.name, 0.0)), 0.0, 0.0]
        for i, s in enumerate(link.visuals):
            _add_shape(spec, body, s, f"{name}/visual{i}", visual=True)
        for i, s in enumerate(link.collisions):
            _add_shape(spec, body, s, f"{name}/collision{i}", visual=False)
        site = body.add_site()
        site.name, site.size, site.group = name, [0.005, 0.005, 0.005], SITE_GROUP
        for j in urdf.child_joints(name):
            add_link(body, j.child, j.T_parent_joint, j)

    add_link(spec.worldbody, urdf.root, np.eye(4), None)

    for name in robot.joint_names:
        a = spec.add_actuator()
        a.name, a.target = name, name
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_motor()
        e = float(urdf.joints[name].effort)
        if np.isfinite(e):
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.ctrlrange = [-e, e]
        else:
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for name in held:  # position servos, after the motors: ctrl[:nq] stays the arm's
        a = spec.add_actuator()
        a.name, a.target = f"hold_{name}", name
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=1.0, kv=0.0)  # gains set from M_ii after compiling
        e = float(urdf.joints[name].effort)
        if np.isfinite(e):
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = [-e, e]
    for j in urdf.moving_joints():
        if j.mimic is not None:
            eq = spec.add_equality()
            eq.name = f"mimic_{j.name}"
            eq.type = mujoco.mjtEq.mjEQ_JOINT
            eq.objtype = mujoco.mjtObj.mjOBJ_JOINT
            eq.name1, eq.name2 = j.name, j.mimic.joint
            data = np.zeros(len(eq.data))
            data[:2] = [j.mimic.offset, j.mimic.multiplier]  # polycoef
            eq.data = data
            eq.solref = [EQ_SOLREF_STEPS * timestep, 1.0]
            eq.solimp = EQ_SOLIMP

    head, up = _groups(robot)
    colliders = [n for n, link in urdf.links.items() if link.collisions]
    for i, a in enumerate(colliders):
        for b in colliders[i + 1 :]:
            if _hops(head[a], head[b], up) <= EXCLUDE_HOPS:
                ex = spec.add_exclude()
                ex.bodyname1, ex.bodyname2 = a, b

    _add_obstacles(spec, obstacles, robot)
    try:
        model = spec.compile()
    except ValueError as e:
        raise InputError(f"MuJoCo cannot compile it: {e}", path=robot.urdf_path) from None
    mj = _index(robot, model, [o.name for o in obstacles])
    if held:
        _tune_held(mj, robot)
    return mj


def _tune_held(mj: MujocoRobot, robot: Robot) -> None:
    """Each held joint's servo: ``kp = M_ii w^2``, ``kv = 2 M_ii w`` (w = 2 pi HELD_HZ), with
    ``M_ii`` MuJoCo's joint-space inertia at home (held joints at their values)."""
    import mujoco

    model = mj.model
    data = mujoco.MjData(model)
    mj.set_state(data, robot.home, np.zeros(len(robot.home)))
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    w = 2.0 * np.pi * HELD_HZ
    for _qa, da, act, _value in mj.held:
        if act < 0:
            continue
        kp, kv = M[da, da] * w * w, 2.0 * M[da, da] * w
        model.actuator_gainprm[act, 0] = kp
        model.actuator_biasprm[act, 1:3] = (-kp, -kv)


def _add_obstacles(spec, obstacles: Sequence[Obstacle], robot: Robot) -> None:
    import mujoco

    types = {
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
        "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    }
    seen = set()
    for ob in obstacles:
        size = np.asarray(ob.size, dtype=float).ravel()
        euler = np.asarray(getattr(ob, "euler", None) or (0.0, 0.0, 0.0), dtype=float)
        pos = np.asarray(ob.pos, dtype=float).ravel()
        if ob.shape not in types or size.size != OBSTACLE_SIZE_LEN[ob.shape]:
            raise ValueError(
                f"obstacle {ob.name!r}: shape {ob.shape!r} with size {size.tolist()}; allowed "
                + ", ".join(f"{k} ({n} numbers)" for k, n in OBSTACLE_SIZE_LEN.items())
            )
        if ob.name in seen or ob.name in robot.urdf.links or pos.size != 3 or euler.size != 3:
            raise ValueError(f"obstacle {ob.name!r}: repeated name or bad pos/euler")
        seen.add(ob.name)
        g = spec.worldbody.add_geom()
        g.name, g.type = ob.name, types[ob.shape]
        g.size = np.r_[size, np.zeros(3 - size.size)]
        g.pos = pos
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.radians(euler), "xyz")
        g.quat = quat
        g.contype, g.conaffinity, g.group = 1, 1, 0
        g.rgba = (0.8, 0.3, 0.3, 1.0)


def _index(robot: Robot, model: mujoco.MjModel, obstacle_names: list[str]) -> MujocoRobot:
    import mujoco

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    q_index = {n: i for i, n in enumerate(robot.joint_names)}
    urdf = robot.sim_urdf if robot.sim_urdf is not None else robot.urdf
    held = []
    for name, value in robot.held.items():
        k = jid(name)
        act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"hold_{name}")
        held.append((int(model.jnt_qposadr[k]), int(model.jnt_dofadr[k]), int(act), float(value)))
    mimic = []
    for j in urdf.moving_joints():
        if j.mimic is not None and j.mimic.joint in robot.held:  # follows a held joint
            k = jid(j.name)
            value = j.mimic.multiplier * robot.held[j.mimic.joint] + j.mimic.offset
            held.append((int(model.jnt_qposadr[k]), int(model.jnt_dofadr[k]), -1, value))
        elif j.mimic is not None:
            k = jid(j.name)
            mimic.append(
                (
                    int(model.jnt_qposadr[k]),
                    int(model.jnt_dofadr[k]),
                    q_index[j.mimic.joint],
                    j.mimic.multiplier,
                    j.mimic.offset,
                )
            )
    ids = [jid(n) for n in robot.joint_names]
    return MujocoRobot(
        model=model,
        qpos_index=np.array([model.jnt_qposadr[k] for k in ids], dtype=int),
        dof_index=np.array([model.jnt_dofadr[k] for k in ids], dtype=int),
        actuator_index=np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in robot.joint_names],
            dtype=int,
        ),
        link_body={
            n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in robot.urdf.links
        },
        link_site={
            n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in robot.urdf.links
        },
        obstacle_geom={
            n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in obstacle_names
        },
        mimic=tuple(mimic),
        held=tuple(held),
    )
