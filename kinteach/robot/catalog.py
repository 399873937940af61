"""Named robots from example-robot-data (``pip install 'kinteach[robots]'``).

``--robot panda`` loads example-robot-data's Franka Panda URDF with kinteach's defaults
(``kinteach.robot.defaults``): the arm's joints actuated, every other joint (gripper fingers,
a mobile base's torso, head and wheels) locked at its home position (``kinteach.robot.lock``)
in the controllers' model, those below the arm (fingers, a hand) held there by a joint servo
in the simulation (``Robot.held``),
``ee`` at the tool link, ``elbow`` mid-chain, home from the description's SRDF
``group_state`` where it has one, else a well-conditioned pose. example-robot-data is found as
an installed Python distribution (its ``cmeel.prefix/share/example-robot-data``) or in
``AMENT_PREFIX_PATH`` (a ROS 2 install).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from kinteach.errors import InputError

PACKAGE = "example-robot-data"


@dataclass(frozen=True, slots=True)
class NamedRobot:
    """A robot of example-robot-data as kinteach runs it.

    Attributes:
        name: the ``--robot`` name.
        urdf: the URDF below the package's ``robots/`` folder.
        srdf, state: an SRDF below ``robots/`` and its ``group_state`` giving the home pose.
        arm: the actuated joints (None: the main chain from the root to ``ee``).
        ee: the ``ee`` link (None: ``kinteach.robot.defaults.default_frames``).
        description: one line for ``kinteach robots list``.
    """

    name: str
    urdf: str
    description: str
    srdf: str | None = None
    state: str | None = None
    arm: tuple[str, ...] | None = None
    ee: str | None = None


def _arm(prefix: str, n: int, first: int = 1) -> tuple[str, ...]:
    return tuple(f"{prefix}{i}_joint" for i in range(first, first + n))


CATALOG: tuple[NamedRobot, ...] = (
    NamedRobot("panda", "panda_description/urdf/panda.urdf", "Franka Emika Panda, 7 DoF",
               "panda_description/srdf/panda.srdf", "default", ee="panda_hand_tcp"),
    NamedRobot("ur3", "ur_description/urdf/ur3_robot.urdf", "Universal Robots UR3, 6 DoF",
               ee="tool0"),
    NamedRobot("ur5", "ur_description/urdf/ur5_robot.urdf", "Universal Robots UR5, 6 DoF",
               ee="tool0"),
    NamedRobot("ur10", "ur_description/urdf/ur10_robot.urdf", "Universal Robots UR10, 6 DoF",
               ee="tool0"),
    NamedRobot("xarm7", "xarm_description/urdf/xarm7.urdf", "UFactory xArm 7, 7 DoF"),
    NamedRobot("kinova", "kinova_description/robots/kinova.urdf", "Kinova Jaco2 6 DoF",
               "kinova_description/srdf/kinova.srdf", "arm_up"),
    NamedRobot("z1", "z1_description/urdf/z1.urdf", "Unitree Z1, 6 DoF (gripper locked)",
               "z1_description/srdf/z1.srdf", "home", arm=tuple(f"joint{i}" for i in range(1, 7)),
               ee="gripperStator"),
    NamedRobot("talos_left_arm", "talos_data/robots/talos_left_arm.urdf",
               "PAL Talos left arm, 6 DoF", arm=_arm("arm_left_", 6, first=2),
               ee="gripper_left_base_link"),
    NamedRobot("tiago", "tiago_description/robots/tiago.urdf",
               "PAL TIAGo arm, 7 DoF (torso, head, hand and wheels locked)",
               arm=_arm("arm_", 7), ee="arm_tool_link"),
)  # fmt: skip


def named_robots() -> dict[str, NamedRobot]:
    return {r.name: r for r in CATALOG}


def package_root() -> Path | None:
    """example-robot-data's package folder (holding ``robots/``), or None when not installed."""
    try:
        from importlib.metadata import PackageNotFoundError, distribution

        dist = distribution(PACKAGE)
        p = Path(str(dist.locate_file(f"cmeel.prefix/share/{PACKAGE}")))
        if (p / "robots").is_dir():
            return p
    except (PackageNotFoundError, OSError):
        pass
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        p = Path(prefix) / "share" / PACKAGE
        if prefix and (p / "robots").is_dir():
            return p
    return None


def urdf_of(robot: NamedRobot) -> Path:
    root = package_root()
    if root is None:
        raise InputError(
            f"robot {robot.name!r} comes from example-robot-data, which is not installed: "
            "pip install 'kinteach[robots]' (or example-robot-data)"
        )
    p = root / "robots" / robot.urdf
    if not p.is_file():
        raise InputError(f"robot {robot.name!r}: example-robot-data has no {robot.urdf}", path=p)
    return p


def srdf_home(robot: NamedRobot) -> dict[str, float]:
    """Joint values of the robot's SRDF ``group_state`` ({} without one)."""
    root = package_root()
    if robot.srdf is None or root is None:
        return {}
    import xml.etree.ElementTree as ET

    p = root / "robots" / robot.srdf
    try:
        doc = ET.parse(p).getroot()
    except (OSError, ET.ParseError) as e:
        raise InputError(f"cannot read SRDF: {e}", path=p) from None
    for gs in doc.findall("group_state"):
        if gs.get("name") == robot.state:
            out = {}
            for j in gs.findall("joint"):
                vals = re.split(r"\s+", (j.get("value") or "").strip())
                if len(vals) == 1 and vals[0]:
                    out[j.get("name", "")] = float(vals[0])
            return out
    return {}
