"""A run log read as a demonstration: a frame's motion and the interaction mask as a ``Demo``.

``read_run_demo`` gives ``learn`` and ``refine`` one frame's columns (``x, y, z`` or the pose
columns of ``reader.POSE_COLUMNS``) with the ``/interaction`` mask at the same times;
``read_run_frames_demo`` several frames side by side. An incomplete log (truncated or
interrupted) is read up to its last complete sample, with a ``RunLogWarning``.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.demo import Demo
from kinteach.errors import InputError
from kinteach.record.reader import POSE_COLUMNS, RunLog


class RunLogWarning(UserWarning):
    """A run log read as a demonstration is incomplete: truncated (no end) or interrupted.

    Attributes: ``path``, ``truncated`` (no end record) and ``status``."""

    def __init__(self, path: str, status: str, truncated: bool, samples: int) -> None:
        self.path, self.status, self.truncated = path, status, truncated
        what = "is truncated (the writer was killed)" if truncated else f"is {status}"
        super().__init__(f"{path}: run log {what}; using its {samples} complete samples")


def warn_if_incomplete(log: RunLog, samples: int) -> None:
    """Warn (``RunLogWarning``) when ``log`` is truncated or was interrupted."""
    import warnings

    if log.truncated or log.status in ("truncated", "interrupted"):
        warnings.warn(RunLogWarning(log.path, log.status, log.truncated, samples), stacklevel=3)


def read_run_demo(
    path: str | Path,
    frame: str | None = None,
    columns: Sequence[str] = ("x", "y", "z"),
    *,
    interaction_frame: str | None = None,
    primitive: Any = None,
) -> Demo:
    """A run's motion of one frame as a Demo, with the interaction mask (for learn/refine).

    Args:
        path: the run log.
        frame: the named frame; default: the run's primitive frame (metadata ``frame``), else
            ``ee`` when logged.
        columns: from x, y, z (position, m) and qw, qx, qy, qz (orientation).
        interaction_frame: whose interaction makes the mask; None: any frame's. The mask holds
            the last logged interaction state at each sample (False before the first).
        primitive: a ``Primitive`` whose dims name frames (``<frame>.x``, ``<frame>.rx``, ...):
            then ``frame`` and ``columns`` are ignored and the demo holds exactly the primitive's
            dims, every frame's position and rotation vector, as :func:`read_run_frames_demo`
            reads them. A plain ``x, y, z`` primitive reads its ``frame``'s position.
    """
    if primitive is not None:
        from kinteach.primitive.frames import is_multiframe

        if is_multiframe(primitive):
            return read_run_frames_demo(path, primitive, interaction_frame=interaction_frame)
        frame = frame or getattr(primitive, "frame", None)
    log = RunLog.open(path)
    _check_samples(log)
    try:
        demo = _run_demo(log, frame, columns, interaction_frame)
        warn_if_incomplete(log, demo.t.size)
        return demo
    except (KeyError, TypeError, AttributeError, IndexError, ValueError, struct.error) as e:
        # the records decoded but do not hold what a kinteach run log writes: corrupt
        raise InputError(
            f"corrupt run log ({type(e).__name__}: {e})".splitlines()[0], path=log.path
        ) from e


def _check_samples(log: RunLog) -> None:
    """A demo from a log holds at most ``limits.MAX_DEMO_SAMPLES`` samples."""
    from kinteach.limits import MAX_DEMO_SAMPLES, check_count

    check_count(log.topic_counts().get("/frames", 0), MAX_DEMO_SAMPLES, "samples in /frames",
                log.path)  # fmt: skip


def _run_demo(
    log: RunLog, frame: str | None, columns: Sequence[str], interaction_frame: str | None
) -> Demo:
    if frame is None:
        frame = log.metadata.get("frame") or ("ee" if "ee" in log.frame_names() else None)
        if frame is None:
            raise InputError(
                f"names no primitive frame; pick one of: {', '.join(log.frame_names())}",
                path=log.path,
            )
    bad = [c for c in columns if c not in POSE_COLUMNS]
    if bad:
        raise InputError(
            f"unknown column {bad[0]!r} for a run log; allowed: {', '.join(POSE_COLUMNS)}",
            path=log.path,
        )
    fields = {POSE_COLUMNS[c][0] for c in columns}
    cols = {f: log._pose_columns(frame, f) for f in fields}
    t = next(iter(cols.values()))[0]
    data = np.stack([cols[POSE_COLUMNS[c][0]][1][:, POSE_COLUMNS[c][1]] for c in columns], axis=1)
    return Demo(t, data, tuple(columns), source=log.path, mask=_mask_at(log, t, interaction_frame))


def read_run_frames_demo(
    path: str | Path,
    primitive: Any,
    *,
    interaction_frame: str | None = None,
    references: Mapping[str, np.ndarray] | None = None,
) -> Demo:
    """A run's motion of every frame of a multi-frame ``primitive`` as a Demo of its dims.

    Columns: the primitive's dims in its order (``kinteach.primitive.frames``):
    ``<frame>.x/y/z`` = the logged world position (m), ``<frame>.rx/ry/rz`` = the rotation
    vector ``vee(log(R_0^T R))`` of the logged orientation (rad), unwrapped along the run, with
    the same ``R_0`` as the primitive: ``references[frame]`` if given, else the one the
    primitive records (``orientation_reference``), else the frame's orientation at the robot's
    home configuration (the robot named by the log's metadata, loaded with the run's frame map).

    Mask: True where the teacher interacted with ``interaction_frame``; None (default): with
    any frame, i.e. the union of the per-frame interaction masks (the last logged state at each
    sample, False before the first), which ``refine`` turns into the correction window.

    Raises InputError (naming the file) when a frame of the primitive is not in ``/frames`` or
    the home orientations are needed but the robot cannot be loaded.
    """
    from kinteach.primitive.frames import split_frames

    parts = split_frames(primitive)
    log = RunLog.open(path)
    _check_samples(log)
    try:
        t, cols = _frames_columns(log, primitive, parts, references)
    except (KeyError, TypeError, AttributeError, IndexError, ValueError, struct.error) as e:
        raise InputError(
            f"corrupt run log ({type(e).__name__}: {e})".splitlines()[0], path=log.path
        ) from e
    dims = tuple(primitive.dims)
    data = np.empty((t.size, len(dims)))  # (T, D)
    for frame, (pos_idx, rot_idx) in parts.items():
        for idx, kind in ((pos_idx, "pos"), (rot_idx, "rot")):
            if idx is not None:
                data[:, list(idx)] = cols[frame, kind]
    warn_if_incomplete(log, t.size)
    return Demo(t, data, dims, source=log.path, mask=_mask_at(log, t, interaction_frame))


def _mask_at(log: RunLog, t: np.ndarray, interaction_frame: str | None) -> np.ndarray:
    """The interaction mask (T,) at times ``t``: the last logged state, False before it."""
    tm, mm = log.interaction_mask(interaction_frame)
    idx = np.searchsorted(tm, t, side="right") - 1
    mask = np.where(idx >= 0, mm[np.clip(idx, 0, None)] if len(mm) else False, False)
    return mask.astype(bool)


def _frames_columns(
    log: RunLog,
    primitive: Any,
    parts: Mapping[str, tuple[Any, Any]],
    references: Mapping[str, np.ndarray] | None,
) -> tuple[np.ndarray, dict[tuple[str, str], np.ndarray]]:
    from kinteach.primitive.frames import orientation_reference, rotation_vectors

    rot_frames = [f for f, (_p, r) in parts.items() if r is not None]
    R0 = {f: np.asarray(R, dtype=float) for f, R in (references or {}).items()}
    refs = (getattr(primitive, "provenance", None) or {}).get("orientation_reference") or {}
    need_home = [f for f in rot_frames if f not in R0 and f not in refs]
    home = _home_orientations(log, need_home) if need_home else {}
    t = None
    out: dict[tuple[str, str], np.ndarray] = {}
    for frame, (pos_idx, rot_idx) in parts.items():
        if pos_idx is not None:
            tf, P = log._pose_columns(frame, "pos")  # (T,), (T, 3)
            t = tf if t is None else t
            out[frame, "pos"] = P
        if rot_idx is not None:
            tf, Qwxyz = log._pose_columns(frame, "quat")  # (T, 4)
            t = tf if t is None else t
            R0f = R0.get(frame)
            if R0f is None:
                R0f = orientation_reference(primitive, frame, home.get(frame))
            out[frame, "rot"] = rotation_vectors(_quat_matrices(Qwxyz), R0f)
    assert t is not None  # split_frames gave at least one frame (else not multi-frame)
    for key, v in out.items():
        if v.shape[0] != t.size:
            raise InputError(
                f"frame {key[0]!r} is logged at {v.shape[0]} samples, others at {t.size}",
                path=log.path,
            )
    return t, out


def _quat_matrices(Q: np.ndarray) -> np.ndarray:
    """Rotation matrices (T, 3, 3) of unit quaternions (T, 4) wxyz (normalized first)."""
    from scipy.spatial.transform import Rotation

    if not np.all(np.isfinite(Q)):
        raise ValueError("orientation with NaN")
    return Rotation.from_quat(Q[:, [1, 2, 3, 0]]).as_matrix()


def _home_orientations(log: RunLog, frames: Sequence[str]) -> dict[str, np.ndarray]:
    """World orientation (3, 3) of ``frames`` at the home of the log's robot."""
    from kinteach.primitive.frames import home_orientations
    from kinteach.robot import load_robot

    name = log.metadata.get("robot", "")
    try:
        config = json.loads(log.metadata.get("config") or "{}")
        frame_map = config.get("frames") or None
        robot = load_robot(name, frames=frame_map)
    except (InputError, ValueError, TypeError) as e:
        raise InputError(
            f"the primitive records no orientation_reference and the run's robot {name!r} "
            f"cannot be loaded for its home orientations ({e})",
            path=log.path,
        ) from None
    return home_orientations(robot, list(frames))
