"""Marker mappings: which robot point each marker's spring pulls, and how hard (TOML).

```toml
robot = "justin19"            # optional: the robot this mapping was written for (checked)
joint_damping = 1.0           # N m s/rad on every joint of the simplified model
posture_stiffness = 0.3       # N m/rad pulling every joint to the robot's home (null space)
base_rotation_stiffness = 200.0   # N m/rad keeping the floating base upright, facing +x

[marker.r_hand]               # one table per marker (the marker file's <name>_x/_y/_z)
frame = "r_hand"              # a robot.toml [frames] name or a URDF link
offset = [0.0, 0.0, 0.0]      # the point in that frame, m (default: the frame origin)
stiffness = 2000.0            # K, N/m
damping = 80.0                # D, N s/m (on the marker's velocity minus the point's)
```
The frames named here are the frames written to the demonstration (in file order, each once).
Unknown keys, wrong types, unknown frames and non-physical values (negative or non-finite
gains, stiffness above ``MAX_STIFFNESS``) are ``InputError``s naming the file and the key.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kinteach._toml import tomllib
from kinteach.errors import InputError
from kinteach.teach.fields import is_finite_number

if TYPE_CHECKING:
    from kinteach.robot import Robot

MAPPINGS_DIR = Path(__file__).resolve().parent / "mappings"
MAX_STIFFNESS = 1e5  # N/m: stiffer springs need a smaller step than the model's 1 ms
TOP_KEYS = {"robot", "joint_damping", "posture_stiffness", "base_rotation_stiffness", "marker"}
MARKER_KEYS = {"frame", "offset", "stiffness", "damping"}


@dataclass(frozen=True, slots=True)
class MarkerSpring:
    """One virtual spring: marker ``marker`` pulls the point ``offset`` (m, in ``link``'s frame)
    of robot frame ``frame`` with stiffness K (N/m) and damping D (N s/m)."""

    marker: str
    frame: str
    link: str
    offset: tuple[float, float, float]
    stiffness: float
    damping: float


@dataclass(frozen=True, slots=True)
class MarkerMapping:
    """All springs plus the simplified model's joint damping (N m s/rad), posture stiffness
    (N m/rad, joints to home) and base rotation stiffness (N m/rad, base to upright)."""

    springs: tuple[MarkerSpring, ...]
    joint_damping: float
    posture_stiffness: float
    base_rotation_stiffness: float = 200.0
    source: str = "<memory>"

    @property
    def markers(self) -> tuple[str, ...]:
        return tuple(s.marker for s in self.springs)

    @property
    def frames(self) -> tuple[str, ...]:
        """The mapped frames, each once, in file order."""
        return tuple(dict.fromkeys(s.frame for s in self.springs))


def default_mapping_path(robot: Robot) -> Path:
    """The shipped mapping for ``robot`` (``kinteach/retarget/mappings/<name>.toml``)."""
    p = MAPPINGS_DIR / f"{robot.name}.toml"
    if not p.is_file():
        shipped = sorted(f.stem for f in MAPPINGS_DIR.glob("*.toml"))
        raise InputError(
            f"no shipped marker mapping for robot {robot.name!r} (shipped: {', '.join(shipped)});"
            " give one with --mapping MAP.toml"
        )
    return p


def _number(v: Any, key: str, p: Path, *, lo: float = 0.0, hi: float = math.inf) -> float:
    if not is_finite_number(v):
        raise InputError(f"{key} must be a finite number, got {str(v)[:40]}", path=p)
    if not lo <= v <= hi:
        raise InputError(f"{key} = {v} is outside [{lo}, {hi}]", path=p)
    return float(v)


def load_mapping(path: str | os.PathLike[str] | None, robot: Robot) -> MarkerMapping:
    """Read a mapping TOML (None: the robot's shipped mapping) and resolve its frames."""
    p = Path(path) if path is not None else default_mapping_path(robot)
    from kinteach.limits import MAX_TOML_BYTES, check_size

    check_size(p, MAX_TOML_BYTES, "marker mapping")
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such mapping file", path=p) from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise InputError(f"cannot read mapping TOML: {e}", path=p) from None
    except (RecursionError, ValueError) as e:  # nesting too deep; an int beyond 4300 digits
        raise InputError(f"cannot read mapping TOML: {str(e)[:80]}", path=p) from None
    unknown = sorted(set(doc) - TOP_KEYS)
    if unknown:
        raise InputError(
            f"unknown key {unknown[0]!r}; allowed: {', '.join(sorted(TOP_KEYS))}", path=p
        )
    if "robot" in doc and doc["robot"] != robot.name:
        raise InputError(f"robot = {doc['robot']!r} but the robot is {robot.name!r}", path=p)
    markers = doc.get("marker")
    if not isinstance(markers, dict) or not markers:
        raise InputError("needs at least one [marker.<name>] table", path=p)
    springs = tuple(_spring(name, m, robot, p) for name, m in markers.items())
    return MarkerMapping(
        springs=springs,
        joint_damping=_number(doc.get("joint_damping", 1.0), "joint_damping", p, hi=1e4),
        posture_stiffness=_number(
            doc.get("posture_stiffness", 0.3), "posture_stiffness", p, hi=1e4
        ),
        base_rotation_stiffness=_number(
            doc.get("base_rotation_stiffness", 200.0), "base_rotation_stiffness", p, hi=1e5
        ),
        source=str(p),
    )


def _spring(name: str, m: Any, robot: Robot, p: Path) -> MarkerSpring:
    key = f"marker.{name}"
    if not isinstance(m, Mapping):
        raise InputError(f"{key} must be a table", path=p)
    unknown = sorted(set(m) - MARKER_KEYS)
    if unknown:
        raise InputError(
            f"{key}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(MARKER_KEYS))}", path=p
        )
    for req in ("frame", "stiffness", "damping"):
        if req not in m:
            raise InputError(f"{key}: missing key {req!r}", path=p)
    if not isinstance(m["frame"], str):
        raise InputError(f"{key}.frame must be a string, got {m['frame']!r}", path=p)
    try:
        link = robot.link(m["frame"])
    except InputError as e:
        raise InputError(f"{key}.frame: {str(e).split(': ', 1)[-1]}", path=p) from None
    off = m.get("offset", [0.0, 0.0, 0.0])
    if not isinstance(off, list) or len(off) != 3:
        raise InputError(f"{key}.offset must be [x, y, z] in metres, got {off!r}", path=p)
    offset = tuple(_number(v, f"{key}.offset", p, lo=-2.0, hi=2.0) for v in off)
    return MarkerSpring(
        marker=name,
        frame=m["frame"],
        link=link,
        offset=offset,  # type: ignore[arg-type]
        stiffness=_number(m["stiffness"], f"{key}.stiffness", p, hi=MAX_STIFFNESS),
        damping=_number(m["damping"], f"{key}.damping", p, hi=1e4),
    )
