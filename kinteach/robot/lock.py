"""Locking joints of a URDF: a locked joint becomes a fixed joint at a given position.

A robot is often simulated with part of its joints: a mobile manipulator's arm with the base,
torso and head still, an arm with its gripper closed. ``lock_joints`` rewrites the URDF text so
that each locked joint is ``type="fixed"`` with its origin moved by the joint's motion at the
locked value: revolute and continuous joints rotate by ``q`` about their axis, prismatic joints
translate by ``q`` along it (``T_parent_child = T_origin T_motion(q)``). A ``<mimic>`` joint
whose leader is locked is locked at ``multiplier q + offset``. Every library that then reads
the text (kinteach's reader, Pinocchio, MuJoCo, yourdfpy) sees the same reduced robot.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from kinteach.errors import InputError
from kinteach.robot.urdf import rpy_matrix


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation matrix (the inverse of ``rpy_matrix``)."""
    sp = -float(R[2, 0])
    cp = math.hypot(float(R[0, 0]), float(R[1, 0]))
    p = math.atan2(sp, cp)
    if cp > 1e-9:
        r = math.atan2(float(R[2, 1]), float(R[2, 2]))
        y = math.atan2(float(R[1, 0]), float(R[0, 0]))
    else:  # gimbal lock: roll and yaw share one axis; put it all in yaw
        r = 0.0
        y = math.atan2(-float(R[0, 1]), float(R[1, 1]))
    return r, p, y


def _floats(el: ET.Element | None, attr: str, default: str) -> np.ndarray:
    text = default if el is None else el.get(attr, default)
    return np.array([float(x) for x in text.split()])


def _motion(jtype: str, axis: np.ndarray, q: float) -> np.ndarray:
    T = np.eye(4)
    if jtype == "prismatic":
        T[:3, 3] = axis * q
    else:  # Rodrigues
        k = axis / np.linalg.norm(axis)
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        T[:3, :3] = np.eye(3) + math.sin(q) * K + (1 - math.cos(q)) * K @ K
    return T


def lock_joints(text: str, values: Mapping[str, float], path: Path) -> str:
    """The URDF ``text`` with each joint of ``values`` (name -> q, rad or m) fixed at q.

    InputError naming ``path`` for an unknown or already fixed joint."""
    root = ET.fromstring(text)
    joints = {j.get("name", ""): j for j in root.findall("joint")}  # read_urdf named them all
    locked = dict(values)
    for name, el in joints.items():  # followers of locked leaders
        mim = el.find("mimic")
        leader = None if mim is None else mim.get("joint")
        if mim is None or leader is None or leader not in values:
            continue
        if el.get("type") == "fixed":
            el.remove(mim)  # a fixed joint's <mimic> (some exporters write one) follows nothing
        else:
            mult = float(mim.get("multiplier", "1"))
            off = float(mim.get("offset", "0"))
            locked.setdefault(name, mult * float(values[leader]) + off)
    for name, q in locked.items():
        el = joints.get(name)
        if el is None or el.get("type") == "fixed":
            movable = [n for n, j in joints.items() if j.get("type") != "fixed"]
            raise InputError(
                f"cannot lock joint {name!r}: not a moving joint; moving joints: "
                f"{', '.join(movable)}",
                path=path,
            )
        o = el.find("origin")
        T = np.eye(4)
        T[:3, :3] = rpy_matrix(_floats(o, "rpy", "0 0 0"))
        T[:3, 3] = _floats(o, "xyz", "0 0 0")
        axis = _floats(el.find("axis"), "xyz", "1 0 0")
        T = T @ _motion(el.get("type", ""), axis, float(q))
        if o is None:
            o = ET.SubElement(el, "origin")
        o.set("xyz", " ".join(repr(float(v)) for v in T[:3, 3]))
        o.set("rpy", " ".join(repr(v) for v in matrix_rpy(T[:3, :3])))
        el.set("type", "fixed")
        for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
            for sub in el.findall(tag):
                el.remove(sub)
    # transmissions of locked joints would name joints that no longer move
    for tr in root.findall("transmission"):
        names = {j.get("name") for j in tr.findall("joint")}
        if names & set(locked):
            root.remove(tr)
    return ET.tostring(root, encoding="unicode")
