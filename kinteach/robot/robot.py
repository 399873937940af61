"""``Robot`` and ``load_robot``: a URDF plus its robot.toml, ready for Pinocchio and MuJoCo.

The joint order of q, qd and tau everywhere in kinteach is Pinocchio's order of the actuated
joints (``Robot.joint_names``); MuJoCo and yourdfpy order a tree differently, so everything is
mapped by joint name (DESIGN.md 6).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from kinteach.errors import InputError
from kinteach.robot.config import RobotConfig, per_joint, read_config, resolve_gains
from kinteach.robot.urdf import Urdf, read_urdf

if TYPE_CHECKING:
    import pinocchio as pin

    from kinteach.robot.dynamics import CoupledDynamics
    from kinteach.robot.mujoco_model import MujocoRobot, Obstacle

URDF_NAME = "robot.urdf"
CONFIG_NAME = "robot.toml"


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


def _find_urdf(spec: str) -> Path:
    from kinteach.resources import data_dir

    p = Path(spec)
    looks_like_path = p.suffix.lower() == ".urdf" or "/" in spec or "\\" in spec or p.exists()
    if not looks_like_path:
        if spec in available_robots():
            return data_dir("robots") / spec / URDF_NAME
        raise InputError(
            f"unknown robot {spec!r}; available: {', '.join(available_robots()) or '(none)'}"
            " (or give a path to a .urdf)"
        )
    if p.is_dir():
        p = p / URDF_NAME
    if not p.is_file():
        raise InputError("URDF file not found", path=p)
    return p


def load_robot(spec: str, frames: Mapping[str, str] | None = None) -> Robot:
    """Load a shipped robot by name ("lwr4", "justin19") or a URDF by path.

    A robot.toml beside the URDF is read if present. ``frames`` (semantic name -> link, e.g. from
    ``--frame ee=LINK``) override and extend its [frames]. Raises InputError (naming the file) for
    an unknown robot, a missing or malformed file, an unknown TOML key, an unknown link or joint,
    a home outside the limits, or a mesh path escaping the robot's folder.
    """
    urdf_path = _find_urdf(str(spec))
    try:
        text = urdf_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read URDF: {e}", path=urdf_path) from None
    urdf = read_urdf(urdf_path, text)
    toml_path = urdf_path.parent / CONFIG_NAME
    cfg = read_config(toml_path) if toml_path.is_file() else RobotConfig()
    where = cfg.path or urdf_path

    from kinteach.robot.pinocchio_model import actuated_joint_names, build_pinocchio

    joints = actuated_joint_names(build_pinocchio(urdf, text))
    all_frames = {**cfg.frames, **dict(frames or {})}
    for sem, link in all_frames.items():
        if link not in urdf.links:
            src = cfg.path if sem in cfg.frames and sem not in (frames or {}) else urdf_path
            raise InputError(
                f"frame {sem!r} names unknown link {link!r}; available links: "
                f"{', '.join(urdf.links)}",
                path=src,
            )
    J = [urdf.joints[n] for n in joints]
    q_min = np.array([j.lower for j in J])
    q_max = np.array([j.upper for j in J])
    home = _home(cfg, joints, q_min, q_max, where)
    urdf_damping = {n: urdf.joints[n].damping for n in joints}
    return Robot(
        name=cfg.name or urdf.name,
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
        armature=per_joint(cfg.armature, joints, "dynamics.armature", where),
        damping=per_joint(
            urdf_damping if cfg.damping is None else cfg.damping, joints, "dynamics.damping", where
        ),
        urdf=urdf,
        description=cfg.description,
    )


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
