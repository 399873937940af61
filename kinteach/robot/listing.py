"""What ``kinteach robots list`` shows: the shipped robots and example-robot-data's named ones,
with their joints and frames (a module of its own: it needs both the catalog and the loader,
which the loader itself needs the catalog for)."""

from __future__ import annotations

from kinteach.robot.catalog import CATALOG, PACKAGE, package_root
from kinteach.robot.robot import available_robots, load_robot


def describe_robots() -> dict:
    """What ``kinteach robots list`` shows: ``{"robots": [...], "example_robot_data": path|None}``;
    each entry ``name``, ``source`` ("shipped" | "example-robot-data"), ``available``, ``dof``,
    ``joints``, ``frames`` (semantic name -> link), ``description`` (``dof``, ``joints`` and
    ``frames`` are null for a named robot whose package is not installed)."""
    root = package_root()
    out = []
    for name in available_robots():
        r = load_robot(name)
        out.append(_entry(name, "shipped", r))
    for named in CATALOG:
        r = load_robot(named.name) if root is not None else None
        out.append(_entry(named.name, PACKAGE, r, named.description))
    return {"robots": out, "example_robot_data": None if root is None else str(root)}


def _entry(name: str, source: str, robot, description: str = "") -> dict:
    return {
        "name": name,
        "source": source,
        "available": robot is not None,
        "dof": None if robot is None else robot.nq,
        "joints": None if robot is None else list(robot.joint_names),
        "frames": None if robot is None else dict(robot.frames),
        "description": description or ("" if robot is None else robot.description),
    }
