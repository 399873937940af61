"""The Pinocchio model of a Robot: URDF kinematics and inertias plus robot.toml armature/damping."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from kinteach.errors import InputError

if TYPE_CHECKING:
    import pinocchio as pin

    from kinteach.robot.urdf import Urdf


def build_pinocchio(urdf: Urdf, urdf_text: str, mimic: bool | None = None) -> pin.Model:
    """Pinocchio's model of the URDF (fixed base; ``<mimic>`` joints as Pinocchio mimic joints,
    which own no coordinate, unless ``mimic=False``: then every moving joint has one).

    Every URDF link is a BODY frame of the model, named after the link. On a model with mimic
    joints Pinocchio 4.1's crba is wrong and computeCoriolisMatrix/computeAllTerms do not work:
    see kinteach.robot.dynamics.
    """
    import pinocchio as pin

    if mimic is None:
        mimic = any(j.mimic is not None for j in urdf.joints.values())
    if any(j.type == "continuous" for j in urdf.joints.values()):
        urdf_text = continuous_as_revolute(urdf_text)
    try:
        model = pin.buildModelFromXML(urdf_text, mimic=mimic)
    except (RuntimeError, ValueError) as e:
        raise InputError(f"Pinocchio cannot read it: {e}", path=urdf.path) from None
    missing = [n for n in urdf.links if not model.existFrame(n, pin.FrameType.BODY)]
    if missing:
        raise InputError(f"Pinocchio dropped links {missing}", path=urdf.path)
    return model


UNBOUNDED_RAD = 1e6  # the "limits" Pinocchio gets for a continuous joint (kinteach keeps +-inf)


def continuous_as_revolute(urdf_text: str) -> str:
    """The URDF with each continuous joint as a revolute one without effective limits.

    Pinocchio models a continuous joint by (cos q, sin q): nq = 2 for nv = 1, where kinteach's q
    has one angle per joint (and MuJoCo an unlimited hinge). A revolute joint with limits
    +-``UNBOUNDED_RAD`` has the same kinematics and dynamics with nq = nv = 1.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(urdf_text)
    for el in root.findall("joint"):
        if el.get("type") == "continuous":
            el.set("type", "revolute")
            lim = el.find("limit")
            if lim is None:
                lim = ET.SubElement(el, "limit")
            lim.set("lower", repr(-UNBOUNDED_RAD))
            lim.set("upper", repr(UNBOUNDED_RAD))
            lim.set("effort", lim.get("effort") or "0")
            lim.set("velocity", lim.get("velocity") or "0")
    return ET.tostring(root, encoding="unicode")


def actuated_joint_names(model: pin.Model) -> tuple[str, ...]:
    """Names of the joints that own a coordinate of q, in Pinocchio's order."""
    names = []
    for jid in range(1, model.njoints):
        if model.joints[jid].nq > 0 and not _is_mimic(model, jid):
            names.append(model.names[jid])
    return tuple(names)


def _is_mimic(model: pin.Model, jid: int) -> bool:
    return "Mimic" in model.joints[jid].shortname()


def set_joint_dynamics(
    model: pin.Model, joints: tuple[str, ...], armature: np.ndarray, damping: np.ndarray
) -> None:
    """Write per-joint armature (kg m^2) and viscous damping (N m s/rad) into ``model``."""
    arm = np.array(model.armature)
    damp = np.array(model.damping)
    for name, a, d in zip(joints, armature, damping, strict=True):
        iv = model.joints[model.getJointId(name)].idx_v
        arm[iv] = a
        damp[iv] = d
    model.armature = arm
    model.damping = damp
