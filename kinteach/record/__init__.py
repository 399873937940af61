"""Run logs: MCAP files (zstd chunks, JSON messages with JSON Schemas) of a simulated run.

Written by a ``RunLogWriter`` (from ``open_run_log``) while the simulation runs (streamed:
memory stays flat), read by ``RunLog`` (numpy series) and ``read_run_demo`` (a frame's motion
+ interaction mask as a Demo, for ``learn`` and ``refine``). Foxglove opens them directly: the
URDF is attached and link poses are ``foxglove.FrameTransforms``. Log time = sim time in ns
from 0, so the same inputs give the same bytes (docs/design.md 3.6).

Topics
------
====================== ========================= ============================================
topic                  schema                    payload
====================== ========================= ============================================
``/joint_state``       kinteach.JointState       names, q (nq,), qd (nv,), tau (nv,)
``/frames``            kinteach.Frames           frames.<name>: pos (3,), quat (4, wxyz),
                                                 ref_pos (3,)|null, ref_quat|null, error_m
``/tf`` (25 Hz)         foxglove.FrameTransforms  transforms[]: timestamp{sec,nsec},
                                                 parent_frame_id, child_frame_id (URDF links),
                                                 translation{x,y,z}, rotation{x,y,z,w}
``/wrench``            kinteach.Wrench           applied[] {frame, point, force, label},
                                                 applied_total (3,), applied_norm,
                                                 tau_ext_est (nv,), f_est (3,), f_est_norm,
                                                 contact_link|null
``/interaction``       kinteach.Interaction      frame, active (the mask), force_norm (N)
``/ttc``               kinteach.TTC              definition ("T1"|"T2"|"T3"), weights w
``/tube``              kinteach.Tube             frame, deviation_t, radius_t (m),
                                                 deviation_r, radius_r (rad)|null
``/robot_description`` std_msgs/String           data: the URDF (once, at t = 0)
other                  kinteach.Generic          any JSON object (``RunLogWriter.message``)
====================== ========================= ============================================

Units: m, rad, s, N, N m; quaternions in ``/frames`` are w, x, y, z (Foxglove's ``/tf`` uses
x, y, z, w as its schema says). Non-finite numbers are stored as null.

Records
-------
- metadata ``kinteach`` (at the start): ``format`` = "kinteach.runlog", ``format_version``,
  ``kinteach_version`` and the writer's metadata (by convention ``robot``, ``frame`` = the
  primitive's frame, ``primitive_sha256``, ``config`` = the resolved configuration as JSON).
- metadata ``kinteach.status`` (at close): ``status`` ok|interrupted|diverged|failed,
  ``end_time_ns``. A log without it (a killed writer) reads as status "truncated".
- attachments ``robot.urdf`` and ``summary.json`` (the run summary, docs/design.md 3.6).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from kinteach.lazy import lazy_getattr
from kinteach.record.factory import open_run_log
from kinteach.record.writer import RunLogWriter

if TYPE_CHECKING:
    from kinteach.record.reader import RunLog
    from kinteach.record.rundemo import read_run_demo

__all__ = ["RunLog", "RunLogWriter", "open_run_log", "read_run_demo"]

# the readers are imported on first use: a run only writes (``kinteach run`` starts faster)
__getattr__ = lazy_getattr(
    __name__, {"RunLog": "kinteach.record.reader", "read_run_demo": "kinteach.record.rundemo"}
)
