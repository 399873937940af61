"""``Robot`` and ``load_robot``: a URDF plus its robot.toml, ready for Pinocchio and MuJoCo.

The joint order of q, qd and tau everywhere in kinteach is Pinocchio's order of the actuated
joints (``Robot.joint_names``); MuJoCo and yourdfpy order a tree differently, so everything is
mapped by joint name (docs/design.md 6).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from kinteach.errors import InputError
from kinteach.robot.config import RobotConfig, per_joint, read_config, resolve_gains
from kinteach.robot.packages import PackageResolver
from kinteach.robot.tube import FALLBACK, TubeDefaults, check_tube_frames
from kinteach.robot.urdf import Urdf, read_urdf

if TYPE_CHECKING:
    import pinocchio as pin

    from kinteach.robot.catalog import NamedRobot
    from kinteach.robot.dynamics import CoupledDynamics
    from kinteach.robot.mujoco_model import MujocoRobot, Obstacle

URDF_NAME = "robot.urdf"
CONFIG_NAME = "robot.toml"
DEFAULT_ARMATURE = 0.01
"""Rotor inertia [kg m^2] (kg on a slide) given to every joint of a robot without robot.toml
[dynamics]: URDFs carry none, but a geared joint reflects 0.01-1 kg m^2 of motor inertia, and
without any a light wrist (0.1-0.2 g m^2 on a UR3's or a Jaco's last joint) makes a 1 kHz
impedance or servo loop diverge within 30 ms. Both simulators get it; it is noted."""
HOME_MAX_CONDITION = 50.0
"""An SRDF pose is taken as home when its ee Jacobian's condition number (rotation rows scaled
by the reach, kinteach.robot.defaults) is at most this; a singular one (a stretched arm) gives way
to the computed well-conditioned pose."""


@dataclass(frozen=True, slots=True)
class Robot:
    """A robot description. Arrays are (nq,) in ``joint_names`` order.

    Attributes:
        name: robot name (robot.toml ``name``, else the URDF's).
        urdf_path, urdf_text: the URDF file and its exact text.
        joint_names: actuated joints in Pinocchio's order (mimic and fixed joints excluded).
        frames: semantic frame -> URDF link (robot.toml [frames] updated by overrides).
        home: home configuration, rad (m for prismatic joints).
        q_min, q_max: position limits (+-inf for continuous joints).
        v_max: velocity limits, rad/s. tau_max: effort limits, N m (+-inf where absent).
        armature: rotor inertia added on each joint, kg m^2; damping: viscous, N m s/rad.
        gains: robot.toml [gains]; joint-keyed tables become (nq,) arrays.
        urdf: the parsed URDF.
        locked: joints fixed out of the controllers' model, at these values (rad or m).
        held: those of ``locked`` below the arm's last joint (gripper fingers, a hand): the
            simulation keeps them as joints held at these values by a joint-space PD servo
            (MuJoCo position actuators, ``kinteach.robot.mujoco_model``), so they stay put
            under gravity and contact; the controllers' Pinocchio model has them locked.
        sim_urdf: the URDF MuJoCo builds (``held`` joints moving), or None: ``urdf``.
        tube: the tube controller's frames and gains (robot.toml [tube], else the fallback
            rule; ``kinteach.robot.tube``).
    """

    name: str
    urdf_path: Path
    urdf_text: str
    joint_names: tuple[str, ...]
    frames: Mapping[str, str]
    home: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    tau_max: np.ndarray
    gains: Mapping[str, Any]
    armature: np.ndarray
    damping: np.ndarray
    urdf: Urdf
    description: str = ""
    notes: tuple[str, ...] = ()  # what loading repaired, completed, locked or defaulted
    locked: Mapping[str, float] = field(default_factory=dict)  # joints fixed at these values
    held: Mapping[str, float] = field(default_factory=dict)  # of locked: servoed in MuJoCo
    sim_urdf: Urdf | None = None  # the URDF MuJoCo simulates (held joints moving), or urdf
    tube: TubeDefaults = FALLBACK  # robot.toml [tube] (kinteach.robot.tube)

    @property
    def nq(self) -> int:
        return len(self.joint_names)

    @property
    def passive_joints(self) -> tuple[str, ...]:
        """Joints coupled to an actuated one by ``<mimic>`` (no coordinate of their own)."""
        return tuple(n for n, j in self.urdf.joints.items() if j.mimic is not None)

    @property
    def links(self) -> tuple[str, ...]:
        return tuple(self.urdf.links)

    def link(self, name: str) -> str:
        """The URDF link of a semantic frame or link name; InputError listing both otherwise."""
        if name in self.frames:
            return self.frames[name]
        if name in self.urdf.links:
            return name
        raise InputError(
            f"unknown frame {name!r}; frames: {', '.join(self.frames) or '(none)'}; "
            f"links: {', '.join(self.urdf.links)}",
            path=self.urdf_path,
        )

    def pinocchio(self) -> tuple[pin.Model, pin.Data]:
        """A fresh Pinocchio model (with armature and damping) and its data."""
        from kinteach.robot.pinocchio_model import build_pinocchio, set_joint_dynamics

        model = build_pinocchio(self.urdf, self.urdf_text)
        set_joint_dynamics(model, self.joint_names, self.armature, self.damping)
        return model, model.createData()

    def dynamics(self) -> CoupledDynamics:
        """Exact M, g, nle, C and a computeAllTerms that work with mimic joints, where Pinocchio
        4.1's crba, computeCoriolisMatrix and computeAllTerms do not (kinteach.robot.dynamics)."""
        from kinteach.robot.dynamics import coupled_dynamics

        return coupled_dynamics(self)

    def frame_id(self, model: pin.Model, name: str) -> int:
        """Pinocchio frame id of a semantic frame or URDF link (its BODY frame)."""
        import pinocchio as pin

        return int(model.getFrameId(self.link(name), pin.FrameType.BODY))

    def mujoco(self, obstacles: Sequence[Obstacle] = (), timestep: float = 0.001) -> MujocoRobot:
        """The MuJoCo model: torque motors, sites at every link, obstacles as static geoms."""
        from kinteach.robot.mujoco_model import build_mujoco

        return build_mujoco(self, obstacles, timestep)


def available_robots() -> list[str]:
    """Names of the shipped robots (folders of ``robots/`` holding a robot.urdf)."""
    from kinteach.resources import data_dir

    root = data_dir("robots")
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if (p / URDF_NAME).is_file())


def _find_urdf(spec: str) -> tuple[Path, NamedRobot | None]:
    from kinteach.resources import data_dir

    p = Path(spec)
    looks_like_path = p.suffix.lower() == ".urdf" or "/" in spec or "\\" in spec or p.exists()
    if not looks_like_path:
        if spec in available_robots():
            return data_dir("robots") / spec / URDF_NAME, None
        from kinteach.robot.catalog import named_robots, urdf_of  # example-robot-data's

        named = named_robots()
        if spec in named:
            return urdf_of(named[spec]), named[spec]
        raise InputError(
            f"unknown robot {spec!r}; available: {', '.join(available_robots()) or '(none)'}"
            f"; with example-robot-data: {', '.join(named)} (or give a path to a .urdf)"
        )
    if p.is_dir():
        p = p / URDF_NAME
    if not p.is_file():
        raise InputError("URDF file not found", path=p)
    return p, None


def load_robot(
    spec: str,
    frames: Mapping[str, str] | None = None,
    package_dirs: Mapping[str, str] | None = None,
) -> Robot:
    """Load a shipped robot by name ("lwr4", "justin19"), a named robot of example-robot-data
    ("panda", "ur5", ...: ``kinteach.robot.catalog``) or a URDF by path.

    A robot.toml beside the URDF is read if present. ``frames`` (semantic name -> link, e.g. from
    ``--frame ee=LINK``) override and extend its [frames]. ``package_dirs`` (NAME -> folder, from
    ``--package-dir``) resolve ``package://`` meshes first (``kinteach.robot.packages``). Without
    a robot.toml, ``ee``, ``elbow`` and the home pose are ``kinteach.robot.defaults``' and every
    joint gets ``DEFAULT_ARMATURE`` (a robot.toml without [frames] gets the default frames). A
    named robot's joints off its arm are locked at home (``kinteach.robot.lock``); moving
    bodies without mass are completed (``kinteach.robot.inertia``); all of it is in ``notes``.
    Raises InputError (naming the file) for an unknown robot, a missing or malformed file, an
    unknown TOML key, an unknown link or joint, a home outside the limits, or a mesh that cannot
    be found or read.
    """
    from kinteach.robot.defaults import arm_chain, default_frames

    urdf_path, named = _find_urdf(str(spec))
    from kinteach.limits import MAX_URDF_BYTES, check_size

    check_size(urdf_path, MAX_URDF_BYTES, "URDF")
    try:
        text = urdf_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read URDF: {e}", path=urdf_path) from None
    resolver = PackageResolver(dict(package_dirs or {}))
    urdf = read_urdf(urdf_path, text, resolver)
    toml_path = urdf_path.parent / CONFIG_NAME
    use_toml = named is None and toml_path.is_file()
    cfg = read_config(toml_path) if use_toml else RobotConfig()
    where = cfg.path or urdf_path

    from kinteach.robot.pinocchio_model import actuated_joint_names, build_pinocchio

    joints = actuated_joint_names(build_pinocchio(urdf, text))
    notes = list(urdf.notes)
    defaults: dict[str, str] = {}
    if not cfg.frames:
        defaults = default_frames(urdf, joints)
        if named is not None and named.ee is not None:
            defaults["ee"] = named.ee
            chain = _chain_to(urdf, joints, named.ee)
            if len(chain) >= 3:
                defaults["elbow"] = urdf.joints[chain[(len(chain) - 1) // 2]].child
        if defaults:
            notes.append("default frames " + ", ".join(f"{k}={v}" for k, v in defaults.items()))
    locked: dict[str, float] = {}
    held: dict[str, float] = {}
    srdf: dict[str, float] = {}
    if named is not None:
        from kinteach.robot.catalog import srdf_home
        from kinteach.robot.lock import lock_joints

        srdf = srdf_home(named)
        arm = named.arm or tuple(
            _chain_to(urdf, joints, defaults.get("ee", "")) or arm_chain(urdf, joints)
        )
        for n in joints:
            if n not in arm:
                j = urdf.joints[n]
                locked[n] = float(np.clip(srdf.get(n, 0.0), j.lower, j.upper))
        below = _below(urdf, arm)
        held = {n: v for n, v in locked.items() if urdf.joints[n].parent in below}
        if held:  # the simulated model keeps them, servoed; the others stay locked there too
            sim_text = text
            rest = {n: v for n, v in locked.items() if n not in held}
            if rest:
                sim_text = lock_joints(text, rest, urdf_path)
        if locked:
            text = lock_joints(text, locked, urdf_path)
            urdf = read_urdf(urdf_path, text, resolver)
            joints = actuated_joint_names(build_pinocchio(urdf, text))
            notes.append(f"locked {len(locked)} joints off the arm: {', '.join(locked)}")
    from kinteach.robot.inertia import complete_inertias

    text, completed = complete_inertias(text, urdf)
    if completed:
        urdf = read_urdf(urdf_path, text, resolver)
        notes.extend(completed)
    sim_urdf = None
    if held:
        sim_urdf = read_urdf(urdf_path, sim_text, resolver)
        sim_text, _ = complete_inertias(sim_text, sim_urdf)
        sim_urdf = read_urdf(urdf_path, sim_text, resolver)
        notes.append(
            f"held {len(held)} joints below the arm by a joint servo in the simulation: "
            + ", ".join(held)
        )
    all_frames = {**defaults, **cfg.frames, **dict(frames or {})}
    for sem, link in all_frames.items():
        if link not in urdf.links:
            src = cfg.path if sem in cfg.frames and sem not in (frames or {}) else urdf_path
            raise InputError(
                f"frame {sem!r} names unknown link {link!r}; available links: "
                f"{', '.join(urdf.links)}",
                path=src,
            )
    if cfg.tube is not FALLBACK:  # robot.toml's own [tube]: its frames must exist
        check_tube_frames(cfg.tube, all_frames, urdf.links, cfg.path or urdf_path)
    J = [urdf.joints[n] for n in joints]
    q_min = np.array([j.lower for j in J])
    q_max = np.array([j.upper for j in J])
    if not cfg.home and "ee" in all_frames and not use_toml:
        from kinteach.robot.defaults import home_condition, well_conditioned_home

        model = build_pinocchio(urdf, text)
        import pinocchio as pin

        fid = model.getFrameId(all_frames["ee"], pin.FrameType.BODY)
        q_srdf = np.clip([srdf.get(n, 0.0) for n in joints], q_min, q_max)
        if named is not None and srdf and home_condition(model, fid, q_srdf) <= HOME_MAX_CONDITION:
            q_home = q_srdf
            notes.append(f"home from the SRDF group_state {named.state!r} (within the limits)")
        else:
            q_home = well_conditioned_home(model, fid, q_min, q_max)
            notes.append("home: a well-conditioned pose of the ee (kinteach.robot.defaults)")
        cfg = RobotConfig(
            **{**_fields(cfg), "home": dict(zip(joints, map(float, q_home), strict=True))}
        )
    home = _home(cfg, joints, q_min, q_max, where)
    armature = cfg.armature
    if not use_toml:
        armature = DEFAULT_ARMATURE
        notes.append(f"armature {DEFAULT_ARMATURE:g} kg m^2 on every joint (no robot.toml)")
    urdf_damping = {n: urdf.joints[n].damping for n in joints}
    return Robot(
        name=cfg.name or (named.name if named is not None else urdf.name),
        urdf_path=urdf_path,
        urdf_text=text,
        joint_names=joints,
        frames=dict(all_frames),
        home=home,
        q_min=q_min,
        q_max=q_max,
        v_max=np.array([j.velocity for j in J]),
        tau_max=np.array([j.effort for j in J]),
        gains=resolve_gains(cfg.gains, joints, where),
        armature=per_joint(armature, joints, "dynamics.armature", where),
        damping=per_joint(
            urdf_damping if cfg.damping is None else cfg.damping, joints, "dynamics.damping", where
        ),
        urdf=urdf,
        description=cfg.description or (named.description if named is not None else ""),
        notes=tuple(notes),
        locked=locked,
        held=held,
        sim_urdf=sim_urdf,
        tube=cfg.tube,
    )


def _below(urdf: Urdf, arm: Sequence[str]) -> set[str]:
    """Links below the arm's last joint (the deepest of ``arm``): its child and descendants."""
    parent_of = {j.child: j.parent for j in urdf.joints.values()}

    def depth(link: str) -> int:
        n = 0
        while link in parent_of:
            link, n = parent_of[link], n + 1
        return n

    last = max((urdf.joints[n] for n in arm if n in urdf.joints), key=lambda j: depth(j.child),
               default=None)  # fmt: skip
    if last is None:
        return set()
    out, todo = set(), [last.child]
    while todo:
        link = todo.pop()
        out.add(link)
        todo.extend(j.child for j in urdf.child_joints(link))
    return out


def _fields(cfg: RobotConfig) -> dict[str, Any]:
    return {k: getattr(cfg, k) for k in RobotConfig.__dataclass_fields__}


def _chain_to(urdf: Urdf, joints: tuple[str, ...], link: str) -> list[str]:
    """Actuated joints on the path from the root to ``link``, root first ([] if unknown)."""
    parent = {j.child: j for j in urdf.joints.values()}
    if link not in urdf.links:
        return []
    out = []
    while link in parent:
        j = parent[link]
        if j.name in joints:
            out.append(j.name)
        link = j.parent
    return out[::-1]


def _home(
    cfg: RobotConfig, joints: tuple[str, ...], q_min: np.ndarray, q_max: np.ndarray, where: Path
) -> np.ndarray:
    unknown = sorted(set(cfg.home) - set(joints))
    if unknown:
        raise InputError(f"home: unknown joints {unknown}; joints: {', '.join(joints)}", path=where)
    home = np.array([cfg.home.get(n, 0.0) for n in joints])
    home = np.where(np.array([n in cfg.home for n in joints]), home, np.clip(home, q_min, q_max))
    bad = [n for n, q, lo, hi in zip(joints, home, q_min, q_max, strict=True) if not lo <= q <= hi]
    if bad:
        raise InputError(f"home outside the joint limits for {bad}", path=where)
    return home
