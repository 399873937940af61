"""Missing or tiny inertias of moving bodies, completed and reported.

A body moved by a joint (the joint's child link and every link fixed to it) must carry mass,
and inertia about the joint's axis, or the joint-space mass matrix is singular there: MuJoCo
then accelerates the joint without bound and Pinocchio's M cannot be inverted. URDFs in the wild
leave ``<inertial>`` out of small links (a tool flange, a finger) or export zeros. For each
moving joint, kinteach checks the body it moves:

- total mass below ``MIN_BODY_MASS_KG``: the child link gets a solid sphere of
  ``COMPLETION_MASS_KG`` and radius ``COMPLETION_RADIUS_M`` at its origin (its own inertial, if
  any, is kept and the sphere added);
- inertia about the joint axis below ``MIN_AXIS_INERTIA_KGM2``: the child link's inertia
  tensor gets ``(2/5) m r^2`` added on its diagonal (a sphere of radius ``COMPLETION_RADIUS_M``
  and the link's mass ``m``).

The completion is written into the URDF text (``<inertial>`` elements), so Pinocchio, MuJoCo and
the run log's URDF all hold the same model, and each completion is one line of the robot's
``notes`` (printed by ``kinteach run``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from kinteach.robot.urdf import Urdf

MIN_BODY_MASS_KG = 1e-3  # a moving body lighter than 1 g is taken as massless
MIN_AXIS_INERTIA_KGM2 = 1e-7  # about the joint axis; a 10 g, 1 cm body has ~4e-7
COMPLETION_MASS_KG = 0.01  # 10 g: negligible against an arm, enough for a finite M
COMPLETION_RADIUS_M = 0.02


def _sub(el: ET.Element, tag: str) -> ET.Element:
    """``el``'s ``<tag>`` (the URDF reader has checked that each ``<inertial>`` has one)."""
    sub = el.find(tag)
    if sub is None:
        raise ValueError(f"<{el.tag}> has no <{tag}>")
    return sub


def _group(urdf: Urdf, link: str) -> list[tuple[str, np.ndarray]]:
    """``(link, T_child_link)`` for ``link`` and every link fixed to it."""
    out, stack = [], [(link, np.eye(4))]
    while stack:
        name, T = stack.pop()
        out.append((name, T))
        for j in urdf.child_joints(name):
            if j.type == "fixed":
                stack.append((j.child, T @ j.T_parent_joint))
    return out


def _axis_inertia(urdf: Urdf, joint) -> tuple[float, float]:
    """(mass [kg], inertia about the joint's axis through its origin [kg m^2]) of its body."""
    a = joint.axis  # (3,) in the child frame
    m_tot, I_axis = 0.0, 0.0
    for name, T in _group(urdf, joint.child):
        ine = urdf.links[name].inertial
        if ine is None or ine.mass <= 0:
            continue
        T_c = T @ ine.T_link_com  # (4, 4) CoM frame in the child frame
        R, r = T_c[:3, :3], T_c[:3, 3]
        I_c = R @ ine.inertia @ R.T  # (3, 3) about the CoM, child axes
        I_o = I_c + ine.mass * (float(r @ r) * np.eye(3) - np.outer(r, r))  # parallel axis
        m_tot += ine.mass
        I_axis += float(a @ I_o @ a)
    return m_tot, I_axis


def complete_inertias(text: str, urdf: Urdf) -> tuple[str, list[str]]:
    """The URDF text with the completions of the module docstring, and one note each."""
    root = ET.fromstring(text)
    links = {el.get("name"): el for el in root.findall("link")}
    notes: list[str] = []
    for j in urdf.moving_joints():
        m, I_axis = _axis_inertia(urdf, j)
        if j.type == "prismatic":
            I_axis = np.inf  # a slide needs mass only
        if m >= MIN_BODY_MASS_KG and I_axis >= MIN_AXIS_INERTIA_KGM2:
            continue
        el = links[j.child]
        ine = el.find("inertial")
        r2 = COMPLETION_RADIUS_M**2
        if m < MIN_BODY_MASS_KG or ine is None:
            mass0 = 0.0
            if ine is not None:
                mass0 = float(_sub(ine, "mass").get("value", "0"))
                el.remove(ine)
            add = 0.4 * COMPLETION_MASS_KG * r2
            ine = ET.SubElement(el, "inertial")
            ET.SubElement(ine, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(ine, "mass", value=repr(mass0 + COMPLETION_MASS_KG))
            ET.SubElement(ine, "inertia", ixx=repr(add), iyy=repr(add), izz=repr(add),
                          ixy="0", ixz="0", iyz="0")  # fmt: skip
            notes.append(
                f"link {j.child!r}: the body joint {j.name!r} moves has {m:g} kg; completed with "
                f"a {COMPLETION_MASS_KG:g} kg sphere of radius {COMPLETION_RADIUS_M:g} m"
            )
        else:
            mass = float(_sub(ine, "mass").get("value", "0")) if ine is not None else 0.0
            add = 0.4 * max(mass, COMPLETION_MASS_KG) * r2
            i_el = _sub(ine, "inertia")
            for k in ("ixx", "iyy", "izz"):
                i_el.set(k, repr(float(i_el.get(k, "0")) + add))
            notes.append(
                f"link {j.child!r}: inertia about joint {j.name!r}'s axis {I_axis:.3g} kg m^2; "
                f"completed with {add:.3g} kg m^2 on the diagonal"
            )
    if not notes:
        return text, []
    return ET.tostring(root, encoding="unicode"), notes
