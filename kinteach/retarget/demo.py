"""The retargeted motion as a demonstration: a Demo, a CSV file and a kinteach run log.

Columns (CSV and Demo), all sampled at the marker times:

- ``t`` (s, the marker file's times);
- the robot's joints in kinteach's order (rad);
- the robot's frames by forward kinematics of those joints **on the robot's fixed base** (what
  the robot does when it plays the joints back), named as multi-frame primitives name their
  dims (``kinteach.primitive.frames``): ``<frame>.x/.y/.z`` (m, world) and ``<frame>.rx/.ry/.rz``
  (rad, rotation vector relative to the frame's orientation at home, unwrapped). Default
  selection: [Lee2011] VI's (``frames.JUSTIN_FRAMES``) when the robot has those frames, else
  every mapped frame as a pose;
- ``base.x/.y/.z`` (m) and ``base.rx/.ry/.rz`` (rad, rotation vector from upright): the floating
  base of the marker-control simulation in the marker world. The fixed-base robot ignores them;
  they say where the performer stood and how far the springs had to move the base.

The run log (``.mcap``) holds ``/joint_state`` (q, qd, tau = 0), ``/frames`` (every selected and
mapped frame, fixed base, with ``ref_pos`` = null), ``/tf`` (every link, fixed base),
``/markers`` (marker positions and the simulated robot points, marker world),
``/floating_base`` (pos, quat wxyz) and metadata ``frame = r_hand`` (when it exists), so
``read_run_demo`` returns the right hand's motion.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from kinteach.demo.types import Demo
from kinteach.fileio import atomic_write

if TYPE_CHECKING:
    from kinteach.retarget.simulate import Retargeted
    from kinteach.robot import Robot

BASE = "base"


def default_frames(robot: Robot, res: Retargeted) -> dict[str, str]:
    """[Lee2011] VI's frame selection if ``robot`` has it, else the mapped frames as poses."""
    from kinteach.primitive.frames import JUSTIN_FRAMES

    if all(f in robot.frames for f in JUSTIN_FRAMES):
        return dict(JUSTIN_FRAMES)
    return dict.fromkeys(res.mapping.frames, "pose")


def _base_rotvec(quat: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    from kinteach.primitive.frames import unwrap_rotation_vectors

    wxyz = np.asarray(quat, dtype=float)
    return unwrap_rotation_vectors(Rotation.from_quat(wxyz[:, [1, 2, 3, 0]]).as_rotvec())


def retargeted_demo(
    robot: Robot, res: Retargeted, frames: Mapping[str, str] | Sequence[str] | None = None
) -> Demo:
    """The Demo of the module docstring (joints, fixed-base frames, floating base)."""
    from kinteach.primitive.frames import frames_demo_from_joints

    spec = default_frames(robot, res) if frames is None else frames
    fdemo = frames_demo_from_joints(robot, res.t, res.q, spec, source=res.mapping.source)
    base = np.hstack([res.base_pos, _base_rotvec(res.base_quat)])  # (T, 6)
    columns = (
        *res.joint_names,
        *fdemo.columns,
        *(f"{BASE}.{a}" for a in ("x", "y", "z", "rx", "ry", "rz")),
    )
    return Demo(res.t, np.hstack([res.q, fdemo.data, base]), columns, source="kinteach retarget")


def demo_csv(demo: Demo, comments: Sequence[str] = ()) -> str:
    """CSV text: ``#`` comments, header, rows (t to 0.1 ms; values to 1e-6)."""
    out = io.StringIO()
    for c in comments:
        out.write(f"# {c}\n")
    out.write(",".join(("t", *demo.columns)) + "\n")
    for tk, row in zip(demo.t, demo.data, strict=True):
        out.write(f"{tk:.4f}," + ",".join(f"{v:.6f}" for v in row) + "\n")
    return out.getvalue().replace("-0.000000", "0.000000")


def write_demo_csv(
    path: str | os.PathLike[str], demo: Demo, *, force: bool, comments: Sequence[str] = ()
) -> None:
    """Write ``demo`` as CSV atomically (same input, same bytes)."""
    atomic_write(path, demo_csv(demo, comments), force=force)


def write_run_log(
    path: str | os.PathLike[str],
    robot: Robot,
    res: Retargeted,
    frames: Sequence[str],
    *,
    force: bool,
    metadata: Mapping[str, str] = {},
    summary: Mapping[str, object] | None = None,
) -> None:
    """Write the retargeted motion as a kinteach run log (module docstring)."""
    import mujoco

    from kinteach.record import open_run_log
    from kinteach.retarget.model import build_floating_model

    fm = build_floating_model(robot, {}, 0.0)
    data = mujoco.MjData(fm.model)
    names = tuple(dict.fromkeys([*frames, *res.mapping.frames]))
    sites = {f: fm.link_site[robot.link(f)] for f in names}
    links = {n: fm.link_site[n] for n in robot.urdf.links}
    ident = np.array([1.0, 0.0, 0.0, 0.0])
    meta = {"robot": robot.name, "source": "kinteach retarget", **dict(metadata)}
    if "r_hand" in names:
        meta.setdefault("frame", "r_hand")
    quat = np.zeros(4)

    def pose(sid: int) -> tuple[np.ndarray, np.ndarray]:
        mujoco.mju_mat2Quat(quat, data.site_xmat[sid])
        return data.site_xpos[sid].copy(), quat.copy()

    zeros = np.zeros(len(res.joint_names))
    with open_run_log(path, force=force, metadata=meta, urdf_text=robot.urdf_text) as log:
        for k, tk in enumerate(res.t):
            fm.set_joints(data, res.q[k], np.zeros(3), ident)
            log.joint_state(tk, res.joint_names, res.q[k], res.qd[k], zeros)
            log.frames(tk, {f: (*pose(s), None, None) for f, s in sites.items()})
            log.transforms(tk, "world", {n: pose(s) for n, s in links.items()})
            log.message(
                "/markers",
                tk,
                {
                    m: {
                        "marker": res.marker_pos[k, i].tolist(),
                        "point": res.point_pos[k, i].tolist(),
                    }
                    for i, m in enumerate(res.markers)
                },
            )
            log.message(
                "/floating_base",
                tk,
                {"pos": res.base_pos[k].tolist(), "quat": res.base_quat[k].tolist()},
            )
        if summary is not None:
            log.summary(summary)
