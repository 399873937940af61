"""A small, strict URDF reader: links, joints, inertials and primitive or mesh shapes.

kinteach reads URDF itself (with the standard library's XML parser) for three reasons: every
problem becomes an ``InputError`` naming the file and the element, the MuJoCo model is built from
exactly what the file says (no importer that fuses links or drops visuals, docs/design.md 6), and
the result is an implementation independent of Pinocchio's and yourdfpy's parsers, which the tests
compare it against.

Supported: joint types revolute, continuous, prismatic, fixed; ``<mimic>``; shapes box, cylinder,
sphere and mesh (STL, OBJ, DAE; ``package://``, ``file://`` and relative names resolved as ROS
does, ``kinteach.robot.packages``). Not URDF, so refused: ``<capsule>``.
Frames: ``T_a_b`` is the pose of frame b in frame a as a (4, 4) homogeneous matrix; URDF ``rpy``
is R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinteach.errors import InputError
from kinteach.robot.meshes import check_suffix
from kinteach.robot.packages import PackageResolver

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
MAX_LINK_MASS_KG = 1e4
"""Largest link mass accepted, kg: 10 t, far above any robot link a hand can teach (an
industrial arm's heaviest link is a few hundred kg); beyond it the simulation is meaningless
(1e300 kg also overflows products of mass and length)."""
MAX_LINK_INERTIA_KGM2 = 1e4
"""Largest principal moment of inertia accepted, kg m^2 (10 t at 1 m)."""
INERTIA_ROUNDING_KGM2 = 1e-6
"""Inertia tensors off by at most this much (a slightly negative moment, a triangle inequality
missed by rounding: CAD exports print few digits) are repaired, and reported; larger errors are
refused. 1e-6 kg m^2 is a 30 g, 1 cm link's moment: far below any link that matters."""


@dataclass(frozen=True, slots=True)
class Shape:
    """One visual or collision shape of a link.

    Attributes:
        kind: "box" | "cylinder" | "sphere" | "mesh".
        size: box full extents (3,) m; cylinder (radius, length) m, axis z; sphere (radius,) m;
            mesh scale (3,).
        T_link_shape: (4, 4) pose of the shape in the link frame.
        mesh: absolute path of the mesh file (kind "mesh" only).
        rgba: colour, or None.
    """

    kind: str
    size: tuple[float, ...]
    T_link_shape: np.ndarray
    mesh: Path | None = None
    rgba: tuple[float, float, float, float] | None = None


@dataclass(frozen=True, slots=True)
class Inertial:
    """Mass (kg), centre-of-mass pose ``T_link_com`` (4, 4) and inertia (3, 3) kg m^2 about the
    CoM, in the frame ``T_link_com``."""

    mass: float
    T_link_com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True, slots=True)
class Link:
    name: str
    inertial: Inertial | None
    visuals: tuple[Shape, ...]
    collisions: tuple[Shape, ...]


@dataclass(frozen=True, slots=True)
class Mimic:
    """``q = multiplier * q_joint + offset``."""

    joint: str
    multiplier: float
    offset: float


@dataclass(frozen=True, slots=True)
class Joint:
    """A URDF joint. Limits in rad (m for prismatic), rad/s, N m (N); +-inf where absent."""

    name: str
    type: str
    parent: str
    child: str
    T_parent_joint: np.ndarray  # (4, 4); the child link frame at q = 0
    axis: np.ndarray  # (3,) unit, in the child link frame
    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float
    mimic: Mimic | None


@dataclass(frozen=True, slots=True)
class Urdf:
    """A parsed URDF tree. ``joints`` keep file order; ``root`` is the one link with no parent."""

    name: str
    path: Path
    links: dict[str, Link]
    joints: dict[str, Joint]
    root: str
    notes: tuple[str, ...] = ()  # what was repaired or completed, one line each

    def child_joints(self, link: str) -> list[Joint]:
        """Joints whose parent is ``link``, in file order."""
        return [j for j in self.joints.values() if j.parent == link]

    def moving_joints(self) -> list[Joint]:
        """Non-fixed joints (actuated and mimic), in file order."""
        return [j for j in self.joints.values() if j.type != "fixed"]


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw to a rotation matrix, R = Rz(y) Ry(p) Rx(r)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _repaired_inertia(I: np.ndarray) -> np.ndarray:
    """The nearest valid tensor: moments clipped at 0, the smallest raised to the triangle."""
    lam, V = np.linalg.eigh(I)
    lam = np.maximum(lam, 0.0)
    lam[0] = max(lam[0], lam[2] - lam[1])
    return V @ np.diag(lam) @ V.T


class _Reader:
    """Parses one file; every error names it."""

    def __init__(self, path: Path, resolver: PackageResolver) -> None:
        self.path = path
        self.folder = path.parent.resolve()
        self.resolver = resolver
        self.notes: list[str] = []

    def fail(self, message: str) -> InputError:
        return InputError(message, path=self.path)

    def floats(self, el: ET.Element, attr: str, n: int, default: str | None = None) -> np.ndarray:
        text = el.get(attr, default)
        if text is None:
            raise self.fail(f"<{el.tag}> needs attribute {attr!r}")
        try:
            v = np.array([float(x) for x in text.split()])
        except ValueError:
            raise self.fail(f"<{el.tag} {attr}={text!r}>: not {n} numbers") from None
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise self.fail(f"<{el.tag} {attr}={text!r}>: expected {n} finite numbers")
        return v

    def origin(self, el: ET.Element | None) -> np.ndarray:
        T = np.eye(4)
        o = None if el is None else el.find("origin")
        if o is not None:
            T[:3, :3] = rpy_matrix(self.floats(o, "rpy", 3, "0 0 0"))
            T[:3, 3] = self.floats(o, "xyz", 3, "0 0 0")
        return T

    def mesh_path(self, filename: str) -> Path:
        if not filename:
            raise self.fail("<mesh> needs attribute 'filename'")
        p = self.resolver.resolve(filename, self.path)
        check_suffix(p, filename, self.path)
        return p

    def shape(self, el: ET.Element, link: str, materials: dict[str, tuple]) -> Shape:
        geo = el.find("geometry")
        if geo is None or len(geo) != 1:
            raise self.fail(f"link {link!r}: <{el.tag}> needs one <geometry> shape")
        g = geo[0]
        if g.tag == "box":
            kind, size = "box", tuple(self.floats(g, "size", 3))
        elif g.tag == "cylinder":
            kind = "cylinder"
            size = (float(self.floats(g, "radius", 1)[0]), float(self.floats(g, "length", 1)[0]))
        elif g.tag == "sphere":
            kind, size = "sphere", (float(self.floats(g, "radius", 1)[0]),)
        elif g.tag == "mesh":
            kind, size = "mesh", tuple(self.floats(g, "scale", 3, "1 1 1"))
        else:
            raise self.fail(
                f"link {link!r}: <{g.tag}> is not a URDF shape (use box, cylinder, sphere or mesh)"
            )
        if kind != "mesh" and min(size) <= 0:
            raise self.fail(f"link {link!r}: <{g.tag}> sizes must be positive, got {size}")
        mesh = self.mesh_path(g.get("filename", "")) if kind == "mesh" else None
        return Shape(kind, size, self.origin(el), mesh, self.rgba(el.find("material"), materials))

    def rgba(self, mat: ET.Element | None, materials: dict[str, tuple]) -> tuple | None:
        if mat is None:
            return None
        color = mat.find("color")
        if color is not None:
            return tuple(float(x) for x in self.floats(color, "rgba", 4))
        return materials.get(mat.get("name", ""))

    def inertial(self, el: ET.Element | None, link: str) -> Inertial | None:
        if el is None:
            return None
        m_el, i_el = el.find("mass"), el.find("inertia")
        if m_el is None or i_el is None:
            raise self.fail(f"link {link!r}: <inertial> needs <mass> and <inertia>")
        mass = float(self.floats(m_el, "value", 1)[0])
        c = {
            k: float(self.floats(i_el, k, 1, "0")[0])
            for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        }
        I = np.array(
            [
                [c["ixx"], c["ixy"], c["ixz"]],
                [c["ixy"], c["iyy"], c["iyz"]],
                [c["ixz"], c["iyz"], c["izz"]],
            ]
        )
        lam = np.linalg.eigvalsh(I)
        tol = 1e-12 * max(1.0, float(np.abs(lam).max()))
        triangle = lam[0] + lam[1] >= lam[2] - tol
        if not (mass <= MAX_LINK_MASS_KG and float(lam[-1]) <= MAX_LINK_INERTIA_KGM2):
            raise self.fail(
                f"link {link!r}: non-physical inertial (mass {mass:g} kg, largest principal "
                f"moment {float(lam[-1]):g} kg m^2; at most {MAX_LINK_MASS_KG:g} kg and "
                f"{MAX_LINK_INERTIA_KGM2:g} kg m^2)"
            )
        fixable = (
            lam[0] >= -INERTIA_ROUNDING_KGM2 and lam[0] + lam[1] >= lam[2] - INERTIA_ROUNDING_KGM2
        )
        if mass >= 0 and fixable and (lam[0] < -tol or not triangle):
            I = _repaired_inertia(I)
            self.notes.append(
                f"link {link!r}: inertia repaired (principal moments {np.round(lam, 9).tolist()} "
                "kg m^2 violated positivity or the triangle inequality by rounding)"
            )
            lam, triangle = np.linalg.eigvalsh(I), True
        if mass < 0 or lam[0] < -tol or not triangle:
            raise self.fail(
                f"link {link!r}: implausible inertial (mass {mass} kg, principal moments "
                f"{np.round(lam, 9).tolist()} kg m^2; need mass >= 0, moments >= 0 and the "
                "triangle inequality)"
            )
        return Inertial(mass, self.origin(el), I)

    def joint_link(self, el: ET.Element, name: str, role: str, links: dict[str, Link]) -> str:
        """The link named by joint ``name``'s ``<parent>`` or ``<child>`` (``role``)."""
        sub = el.find(role)
        link = None if sub is None else sub.get("link")
        if link is None or link not in links:
            raise self.fail(
                f"joint {name!r}: {role} link {link!r} is not defined; "
                f"available links: {', '.join(links)}"
            )
        return link

    def joint(self, el: ET.Element, links: dict[str, Link]) -> Joint:
        name, jtype = el.get("name"), el.get("type")
        if not name:
            raise self.fail("a <joint> has no name")
        if jtype not in JOINT_TYPES:
            raise self.fail(
                f"joint {name!r}: type {jtype!r} is not supported (use {', '.join(JOINT_TYPES)})"
            )
        parent = self.joint_link(el, name, "parent", links)
        child = self.joint_link(el, name, "child", links)
        ax = el.find("axis")
        axis = np.array([1.0, 0.0, 0.0]) if ax is None else self.floats(ax, "xyz", 3)
        if jtype != "fixed":
            if np.linalg.norm(axis) < 1e-9:
                raise self.fail(f"joint {name!r}: zero axis")
            axis = axis / np.linalg.norm(axis)
        lim = el.find("limit")
        lower, upper, velocity, effort = -np.inf, np.inf, np.inf, np.inf
        if jtype == "fixed":
            lim = None  # a fixed joint's limits mean nothing (exporters write zeros there)
        if lim is not None:
            velocity = (
                float(self.floats(lim, "velocity", 1, "inf")[0]) if lim.get("velocity") else np.inf
            )
            effort = float(self.floats(lim, "effort", 1)[0]) if lim.get("effort") else np.inf
            for what, v in (("velocity", velocity), ("effort", effort)):
                if v == 0.0:  # "unknown" in many exported URDFs; a limit of 0 cannot move
                    self.notes.append(f"joint {name!r}: <limit {what}=0> read as no limit")
            velocity = np.inf if velocity == 0.0 else velocity
            effort = np.inf if effort == 0.0 else effort
            if jtype in ("revolute", "prismatic"):
                lower = float(self.floats(lim, "lower", 1, "0")[0])
                upper = float(self.floats(lim, "upper", 1, "0")[0])
        elif jtype in ("revolute", "prismatic"):
            raise self.fail(f"joint {name!r}: a {jtype} joint needs <limit>")
        if lower > upper or velocity <= 0 or effort <= 0:
            raise self.fail(
                f"joint {name!r}: bad <limit> (lower {lower}, upper {upper}, "
                f"velocity {velocity}, effort {effort})"
            )
        dyn = el.find("dynamics")
        damping = 0.0 if dyn is None else float(self.floats(dyn, "damping", 1, "0")[0])
        mim = el.find("mimic")
        mimic = None
        if mim is not None and jtype != "fixed":  # a fixed joint's <mimic> moves nothing
            mimic = Mimic(
                mim.get("joint", ""),
                float(self.floats(mim, "multiplier", 1, "1")[0]),
                float(self.floats(mim, "offset", 1, "0")[0]),
            )
        T = self.origin(el)
        return Joint(
            name, jtype, parent, child, T, axis, lower, upper, velocity, effort, damping, mimic
        )

    def read(self, text: str) -> Urdf:
        try:
            root = ET.fromstring(text)
        except ET.ParseError as e:
            raise self.fail(f"not valid XML: {e}") from None
        if root.tag != "robot":
            raise self.fail(f"top element is <{root.tag}>, not <robot>")
        materials = {}
        for m in root.findall("material"):
            rgba = self.rgba(m, {})
            if rgba is not None:
                materials[m.get("name", "")] = rgba
        links: dict[str, Link] = {}
        for el in root.findall("link"):
            name = el.get("name")
            if not name or name in links:
                raise self.fail(f"link name {name!r} is missing or repeated")
            links[name] = Link(
                name,
                self.inertial(el.find("inertial"), name),
                tuple(self.shape(v, name, materials) for v in el.findall("visual")),
                tuple(self.shape(c, name, materials) for c in el.findall("collision")),
            )
        if not links:
            raise self.fail("defines no <link>")
        joints: dict[str, Joint] = {}
        for el in root.findall("joint"):
            j = self.joint(el, links)
            if j.name in joints:
                raise self.fail(f"joint name {j.name!r} is repeated")
            joints[j.name] = j
        return Urdf(
            root.get("name", self.path.stem),
            self.path,
            links,
            joints,
            self.check_tree(links, joints),
            tuple(self.notes),
        )

    def check_tree(self, links: dict[str, Link], joints: dict[str, Joint]) -> str:
        parent_of: dict[str, str] = {}
        for j in joints.values():
            if j.child in parent_of:
                raise self.fail(f"link {j.child!r} has two parent joints")
            parent_of[j.child] = j.name
            if j.mimic is not None:
                if j.mimic.joint not in joints or joints[j.mimic.joint].type == "fixed":
                    raise self.fail(f"joint {j.name!r} mimics unknown joint {j.mimic.joint!r}")
                if joints[j.mimic.joint].mimic is not None:
                    raise self.fail(f"joint {j.name!r} mimics {j.mimic.joint!r}, itself a mimic")
        roots = [n for n in links if n not in parent_of]
        if len(roots) != 1:
            raise self.fail(f"needs exactly one root link, found {roots}")
        seen, stack = set(), [roots[0]]
        while stack:
            link = stack.pop()
            seen.add(link)
            stack.extend(j.child for j in joints.values() if j.parent == link)
        if len(seen) != len(links):
            raise self.fail(
                f"links not connected to the root (or in a loop): {sorted(set(links) - seen)}"
            )
        return roots[0]


def read_urdf(path: Path, text: str | None = None, resolver: PackageResolver | None = None) -> Urdf:
    """Parse the URDF at ``path`` (or ``text``, with ``path`` used for messages and meshes);
    ``resolver`` finds ``package://`` meshes (default: ROS's search, no --package-dir)."""
    if text is None:
        from kinteach.limits import MAX_URDF_BYTES, check_size

        check_size(path, MAX_URDF_BYTES, "URDF")
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise InputError(f"cannot read URDF: {e.strerror or e}", path=path) from None
    return _Reader(path, resolver or PackageResolver()).read(text)
