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
    try:
        model = pin.buildModelFromXML(urdf_text, mimic=mimic)
    except (RuntimeError, ValueError) as e:
        raise InputError(f"Pinocchio cannot read it: {e}", path=urdf.path) from None
    missing = [n for n in urdf.links if not model.existFrame(n, pin.FrameType.BODY)]
    if missing:
        raise InputError(f"Pinocchio dropped links {missing}", path=urdf.path)
    return model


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
