"""Scenes (docs/design.md 3.5): static obstacles around the robot, read from TOML.

```toml
name = "a post beside the robot"
[[obstacle]]
name = "post"            # unique
shape = "cylinder"       # box | sphere | cylinder | capsule
pos = [0.0, 0.7, 0.5]    # world, m
size = [0.05, 0.5]       # MuJoCo geom size, m (below)
euler = [0.0, 0.0, 0.0]  # degrees, MuJoCo's default intrinsic x-y-z sequence (optional)
```
Sizes follow MuJoCo: box (3,) half-extents; sphere (1,) radius; cylinder and capsule (2,)
radius and half-length along the local z axis. All sizes > 0 and at most 100 m; coordinates
within 100 m of the origin. Anything else is an InputError naming the file and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from kinteach.teach.fields import Table, read_toml

SHAPES = ("box", "sphere", "cylinder", "capsule")
SIZE_LEN = {"box": 3, "sphere": 1, "cylinder": 2, "capsule": 2}
SIZE_NAMES = {
    "box": "half-extents [hx, hy, hz]",
    "sphere": "[radius]",
    "cylinder": "[radius, half-length]",
    "capsule": "[radius, half-length]",
}
COORD_BOUND = 100.0  # m, |pos| components and sizes
OBSTACLE_KEYS = ("name", "shape", "pos", "size", "euler")


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A static obstacle.

    Attributes:
        name: unique in the scene (also its MuJoCo geom name).
        shape: box | sphere | cylinder | capsule.
        pos: (3,) world position of its centre, m.
        size: MuJoCo size, m (see the module docstring).
        euler: (3,) orientation, degrees, intrinsic x-y-z (MuJoCo's default ``eulerseq``).
    """

    name: str
    shape: str
    pos: tuple[float, float, float]
    size: tuple[float, ...]
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"obstacle {self.name!r}: shape must be one of {SHAPES}")
        if len(self.size) != SIZE_LEN[self.shape] or not all(s > 0 for s in self.size):
            raise ValueError(
                f"obstacle {self.name!r}: {self.shape} size must be {SIZE_NAMES[self.shape]}, "
                f"all > 0, got {list(self.size)}"
            )
        if len(self.pos) != 3 or len(self.euler) != 3:
            raise ValueError(f"obstacle {self.name!r}: pos and euler need 3 numbers each")

    @property
    def quat_wxyz(self) -> tuple[float, float, float, float]:
        """Orientation as a unit quaternion (w, x, y, z): q = q_x(a) q_y(b) q_z(c)."""
        q = (1.0, 0.0, 0.0, 0.0)
        for axis, deg in enumerate(self.euler):
            h = math.radians(deg) / 2
            e = [math.cos(h), 0.0, 0.0, 0.0]
            e[axis + 1] = math.sin(h)
            q = _qmul(q, tuple(e))  # type: ignore[arg-type]
        return q

    @property
    def mujoco_size(self) -> tuple[float, float, float]:
        """``size`` padded with zeros to MuJoCo's 3 numbers."""
        return (*self.size, *(0.0,) * (3 - len(self.size)))  # type: ignore[return-value]


@dataclass(frozen=True, slots=True)
class Scene:
    """Obstacles of a run (``--scene``)."""

    name: str = ""
    obstacles: tuple[Obstacle, ...] = ()

    def __getitem__(self, name: str) -> Obstacle:
        for o in self.obstacles:
            if o.name == name:
                return o
        names = ", ".join(o.name for o in self.obstacles) or "(none)"
        raise KeyError(f"no obstacle {name!r}; obstacles: {names}")


def _qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file; InputError names the file and the key."""
    top = Table(read_toml(path), "", path)
    name = top.string("name", Path(path).stem)
    top.string("description", "")
    obstacles: list[Obstacle] = []
    seen: dict[str, str] = {}
    for t in top.tables("obstacle"):
        oname = t.string("name")
        if not oname.strip():
            t.fail(t.key("name"), "must not be empty")
        if oname in seen:
            t.fail(t.key("name"), f"repeats {oname!r} (first in {seen[oname]})")
        seen[oname] = t.where
        shape = t.string("shape", choices=SHAPES)
        pos = t.vector("pos", bound=COORD_BOUND, unit="m")
        if pos is None:
            t.fail(t.key("pos"), "is required")
        if not t.has("size"):
            t.fail(t.key("size"), f"is required: {shape} {SIZE_NAMES[shape]}, m")
        n = SIZE_LEN[shape]
        raw = t.data["size"]
        if not isinstance(raw, list) or len(raw) != n:
            t.fail(t.key("size"), f"a {shape} takes {SIZE_NAMES[shape]} ({n} numbers), got {raw!r}")
        size = t.vector("size", length=n, bound=COORD_BOUND, positive=True, unit="m")
        euler = t.vector("euler", (0.0, 0.0, 0.0), bound=360.0, unit="deg")
        t.finish(OBSTACLE_KEYS)
        obstacles.append(Obstacle(oname, shape, pos, size, euler))  # type: ignore[arg-type]
    top.finish(("name", "description", "obstacle"))
    return Scene(name=name, obstacles=tuple(obstacles))
