"""JSON Schemas of the run-log topics (MCAP schema encoding ``jsonschema``).

Messages are JSON (message encoding ``json``), so Foxglove and the ``mcap`` CLI read them with no
generated code. ``foxglove.FrameTransforms`` follows Foxglove's published schema exactly (field
names and nesting), so Foxglove's 3D panel places the URDF's links from ``/tf``.
"""

from __future__ import annotations

import json
from typing import Any

_NUM = {"type": "number"}
_NUM_OR_NULL = {"type": ["number", "null"]}
_STR_OR_NULL = {"type": ["string", "null"]}


def _vec(n: int | None, desc: str, nullable: bool = False) -> dict[str, Any]:
    s: dict[str, Any] = {"type": ["array", "null"] if nullable else "array", "items": _NUM}
    if n is not None:
        s["minItems"] = s["maxItems"] = n
    s["description"] = desc
    return s


def _obj(title: str, desc: str, props: dict[str, Any], required: list[str]) -> dict[str, Any]:
    return {
        "title": title,
        "description": desc,
        "type": "object",
        "properties": props,
        "required": required,
    }


JOINT_STATE = _obj(
    "kinteach.JointState",
    "Joint positions (rad or m), velocities (per s) and commanded torques (N m or N).",
    {
        "names": {"type": "array", "items": {"type": "string"}},
        "q": _vec(None, "joint positions"),
        "qd": _vec(None, "joint velocities"),
        "tau": _vec(None, "commanded joint torques"),
    },
    ["names", "q", "qd", "tau"],
)

_POSE = _obj(
    "kinteach.FramePose",
    "A named frame's actual and reference pose, world frame; quaternions w, x, y, z.",
    {
        "pos": _vec(3, "actual position, m"),
        "quat": _vec(4, "actual orientation, w x y z"),
        "ref_pos": _vec(3, "reference position, m", nullable=True),
        "ref_quat": _vec(4, "reference orientation, w x y z", nullable=True),
        "error_m": {"type": ["number", "null"], "description": "|pos - ref_pos|, m"},
    },
    ["pos", "quat", "ref_pos", "ref_quat", "error_m"],
)

FRAMES = _obj(
    "kinteach.Frames",
    "The named frames (robot.toml [frames]) at one time step.",
    {"frames": {"type": "object", "additionalProperties": _POSE}},
    ["frames"],
)

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
    "description": "Timestamp of transform",
}


def _xyz(title: str, keys: str, desc: str) -> dict[str, Any]:
    return _obj(title, desc, {k: {"type": "number"} for k in keys}, list(keys))


FRAME_TRANSFORMS = {
    "title": "foxglove.FrameTransforms",
    "description": "An array of FrameTransform messages",
    "type": "object",
    "properties": {
        "transforms": {
            "type": "array",
            "items": _obj(
                "foxglove.FrameTransform",
                "A transform between two reference frames in 3D space",
                {
                    "timestamp": _TIME,
                    "parent_frame_id": {"type": "string"},
                    "child_frame_id": {"type": "string"},
                    "translation": _xyz("foxglove.Vector3", "xyz", "Translation"),
                    "rotation": _xyz("foxglove.Quaternion", "xyzw", "Rotation"),
                },
                ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
            ),
            "description": "Array of transforms",
        }
    },
    "required": ["transforms"],
}

WRENCH = _obj(
    "kinteach.Wrench",
    "Applied forces (ground truth) and the estimated external joint torque and force.",
    {
        "applied": {
            "type": "array",
            "items": _obj(
                "kinteach.AppliedForce",
                "A force at a point of a frame (point in that frame, force in the world frame).",
                {
                    "frame": {"type": "string"},
                    "point": _vec(3, "m, in the frame"),
                    "force": _vec(3, "N, world frame"),
                    "label": {"type": "string"},
                },
                ["frame", "point", "force"],
            ),
        },
        "applied_total": _vec(3, "sum of the applied forces, N, world frame"),
        "applied_norm": {"type": "number", "description": "|applied_total|, N"},
        "tau_ext_est": _vec(None, "estimated external joint torque", nullable=True),
        "f_est": _vec(
            3, "estimated external force at the contact point, N, world frame", nullable=True
        ),
        "f_est_norm": {"type": ["number", "null"], "description": "|f_est|, N"},
        "contact_link": _STR_OR_NULL,
    },
    ["applied", "applied_total", "tau_ext_est", "f_est", "contact_link"],
)

INTERACTION = _obj(
    "kinteach.Interaction",
    "Whether a teacher interacts with a frame now (the interaction mask), and how hard.",
    {"frame": {"type": "string"}, "active": {"type": "boolean"}, "force_norm": _NUM},
    ["frame", "active", "force_norm"],
)

TTC = _obj(
    "kinteach.TTC",
    "Task Transition Control: the desired task definition and the barycentric weights w.",
    {"definition": {"type": "string"}, "weights": _vec(None, "w, in the simplex")},
    ["definition", "weights"],
)

TUBE = _obj(
    "kinteach.Tube",
    "A frame's deviation from its reference against the refinement tube radius.",
    {
        "frame": {"type": "string"},
        "deviation_t": {"type": "number", "description": "translation deviation, m"},
        "radius_t": {"type": "number", "description": "translation tube radius, m"},
        "deviation_r": {"type": ["number", "null"], "description": "rotation deviation, rad"},
        "radius_r": {"type": ["number", "null"], "description": "rotation tube radius, rad"},
    },
    ["frame", "deviation_t", "radius_t", "deviation_r", "radius_r"],
)

ROBOT_DESCRIPTION = _obj(
    "std_msgs/String",
    "The robot's URDF (also attached as robot.urdf).",
    {"data": {"type": "string"}},
    ["data"],
)

GENERIC = {"title": "kinteach.Generic", "description": "Any JSON object.", "type": "object"}

# topic -> (schema name, schema)
TOPIC_SCHEMAS: dict[str, tuple[str, dict[str, Any]]] = {
    "/joint_state": ("kinteach.JointState", JOINT_STATE),
    "/frames": ("kinteach.Frames", FRAMES),
    "/tf": ("foxglove.FrameTransforms", FRAME_TRANSFORMS),
    "/wrench": ("kinteach.Wrench", WRENCH),
    "/interaction": ("kinteach.Interaction", INTERACTION),
    "/ttc": ("kinteach.TTC", TTC),
    "/tube": ("kinteach.Tube", TUBE),
    "/robot_description": ("std_msgs/String", ROBOT_DESCRIPTION),
}


def schema_bytes(schema: dict[str, Any]) -> bytes:
    """The schema as stored: sorted keys, compact, UTF-8 (deterministic)."""
    return json.dumps(schema, sort_keys=True, separators=(",", ":")).encode("utf-8")
