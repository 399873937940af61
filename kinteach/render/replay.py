"""What a run log holds for a picture: the robot's joint states, its frames' actual and reference
positions, the tube radius, the teacher's forces and the estimated contact, on the log's times.

``load_replay(path)`` reads them once into arrays (the log's topics at its rate, 100 Hz by
default: a few MB for minutes of run); ``Replay.at(t)`` is the last sample at or before sim
time ``t`` (a frame shows what the log said then, nothing interpolated).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.errors import InputError


@dataclass(frozen=True, slots=True)
class Push:
    """One teacher force at one instant: the world point it acts at [m] and the force [N]."""

    frame: str
    point: tuple[float, float, float]
    force: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Sample:
    """The log at one instant (see ``Replay.at``)."""

    t: float
    q: np.ndarray  # (nq,) rad, kinteach's joint order
    pushes: tuple[Push, ...]
    contact_link: str | None
    f_est: np.ndarray | None  # (3,) N, estimated external force at the contact


@dataclass(frozen=True, slots=True)
class Replay:
    """A run log's series for rendering.

    Attributes:
        robot: the robot's name or path as the run's metadata gives it.
        frame: the primitive's frame (``ee`` by default).
        t: (T,) s, the joint-state times. q: (T, nq) rad.
        path: (P, 3) m, the frame's actual position; ref: (P, 3) m its reference (NaN where
            none); path_t: (P,) s their times. radius: (P,) m the tube radius (NaN: no tube).
        wrench_t: (W,) s; wrench: the /wrench messages (teacher forces, contact estimate).
        urdf: the URDF attached to the log (to rebuild a robot that is not shipped).
    """

    robot: str
    frame: str
    t: np.ndarray
    q: np.ndarray
    path_t: np.ndarray
    path: np.ndarray
    ref: np.ndarray
    radius: np.ndarray
    wrench_t: np.ndarray
    wrench: tuple[Mapping[str, Any], ...]
    urdf: str | None

    @property
    def duration(self) -> float:
        """Sim time of the last joint state [s]."""
        return float(self.t[-1])

    def at(self, t: float) -> Sample:
        """The last logged state at or before ``t`` (the first one before the log starts)."""
        i = max(0, int(np.searchsorted(self.t, t + 1e-9, side="right")) - 1)
        pushes: tuple[Push, ...] = ()
        link, f_est = None, None
        if self.wrench_t.size:
            j = max(0, int(np.searchsorted(self.wrench_t, t + 1e-9, side="right")) - 1)
            w = self.wrench[j]
            pushes = tuple(
                Push(str(a.get("frame", "")), tuple(a["point"]), tuple(a["force"]))
                for a in w.get("applied", [])
                if a.get("point") is not None and a.get("force") is not None
            )
            link = w.get("contact_link")
            if w.get("f_est") is not None and None not in w["f_est"]:
                f_est = np.asarray(w["f_est"], dtype=float)
        return Sample(float(self.t[i]), self.q[i], pushes, link, f_est)


def _xyz(v: Any) -> list[float]:
    return [np.nan] * 3 if v is None else [np.nan if x is None else float(x) for x in v]


def load_replay(path: str | Path) -> Replay:
    """Read a run log's series for rendering (InputError for a file that is not one)."""
    from kinteach.record import RunLog

    log = RunLog.open(path)
    t, states = log.messages("/joint_state")
    if not states:
        raise InputError("the run log has no /joint_state messages to replay", path=path)
    frame = str(log.metadata.get("frame", "ee"))
    ft, fmsgs = log.messages("/frames")
    path_xyz, ref_xyz = [], []
    for m in fmsgs:
        f = m.get("frames", {}).get(frame, {})
        path_xyz.append(_xyz(f.get("pos")))
        ref_xyz.append(_xyz(f.get("ref_pos")))
    radius = np.full(len(ft), np.nan)
    if "/tube" in log.topics():
        tt, tubes = log.messages("/tube")
        by_t = {}
        for ti, m in zip(tt, tubes, strict=True):
            if m.get("frame") == frame and m.get("radius_t") is not None:
                by_t[round(float(ti), 6)] = float(m["radius_t"])
        radius = np.array([by_t.get(round(float(ti), 6), np.nan) for ti in ft])
    wt, wmsgs = log.messages("/wrench") if "/wrench" in log.topics() else (np.zeros(0), [])
    return Replay(
        robot=str(log.metadata.get("robot", "")),
        frame=frame,
        t=np.asarray(t, dtype=float),
        q=np.array([m["q"] for m in states], dtype=float),
        path_t=np.asarray(ft, dtype=float),
        path=np.array(path_xyz, dtype=float).reshape(-1, 3),
        ref=np.array(ref_xyz, dtype=float).reshape(-1, 3),
        radius=radius,
        wrench_t=np.asarray(wt, dtype=float),
        wrench=tuple(wmsgs),
        urdf=log.urdf_text,
    )
