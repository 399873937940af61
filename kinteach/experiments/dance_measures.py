"""b-dance's measures of a primitive's generated motion and of a run log: the hand's height,
its tube radius and excess, how far a frame moved (``kinteach.experiments.b_dance``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinteach.experiments.dance_teacher import EVAL_SPAN_S, HAND

WINDOW_MARGIN_S = 0.5  # s: "outside the correction windows" keeps this distance from them


def columns(part: tuple[int, int, int] | None, frame: str, what: str) -> list[int]:
    """The dim indices of ``frame``'s position or rotation triple (``split_frames``)."""
    if part is None:
        raise ValueError(f"the primitive has no {what} dims for frame {frame!r}")
    return list(part)


def span_shift(prim: Any, g0: Any, g1: Any, frame: str, comp: str, u: Any = None) -> float:
    """Mean over ``EVAL_SPAN_S`` of the generated change g0 -> g1 of ``frame``'s position
    (``comp = "t"``, m) or rotation vector (``"r"``, rad): its norm, or its component along the
    unit vector ``u`` (3,)."""
    from kinteach.primitive.frames import split_frames

    pos, rot = split_frames(prim)[frame]
    idx = columns(pos, frame, "position") if comp == "t" else columns(rot, frame, "rotation")
    n = min(len(g0.t), len(g1.t))
    span = (g0.t[:n] >= EVAL_SPAN_S[0]) & (g0.t[:n] <= EVAL_SPAN_S[1])
    d = g1.mean[:n, idx][span] - g0.mean[:n, idx][span]  # (S, 3)
    if u is None:
        return float(np.mean(np.linalg.norm(d, axis=1)))
    return float(np.mean(d @ (np.asarray(u, dtype=float) / np.linalg.norm(u))))


def _column(prim: Any, traj: Any, dim: str) -> np.ndarray:
    return traj.mean[:, prim.dims.index(dim)]


def hand_excess(log: Path) -> float:
    """Largest excess [m] of the right hand's deviation over its tube radius in a run log."""
    from kinteach.record import RunLog

    s = RunLog.open(log).series("/tube", frame=HAND)
    return float(np.nanmax(np.asarray(s["deviation_t"]) - np.asarray(s["radius_t"])))


def hand_radius(prim: Any, traj: Any) -> float:
    """Mean r_hand translation tube radius [m] over ``EVAL_SPAN_S`` (kinteach.sim.multiframe's
    ``3 sqrt(trace var) + eps_t``)."""
    from kinteach.primitive.frames import split_frames
    from kinteach.sim.multiframe import DEFAULT_EPS_T

    pos, _ = split_frames(prim)[HAND]
    r = 3.0 * np.sqrt(traj.var[:, columns(pos, HAND, "position")].sum(axis=1)) + DEFAULT_EPS_T
    span = (traj.t >= EVAL_SPAN_S[0]) & (traj.t <= EVAL_SPAN_S[1])
    return float(np.mean(r[span]))


def mean_height(prim: Any, traj: Any) -> float:
    """Mean generated right-hand z over ``EVAL_SPAN_S`` [m]."""
    span = (traj.t >= EVAL_SPAN_S[0]) & (traj.t <= EVAL_SPAN_S[1])
    return float(np.mean(_column(prim, traj, f"{HAND}.z")[span]))


def windows_outside(t: np.ndarray, windows: Sequence[tuple[float, float]]) -> np.ndarray:
    """(T,) True where ``t`` keeps ``WINDOW_MARGIN_S`` from every correction window."""
    out = np.ones(t.shape, dtype=bool)
    for a, b in windows:
        out &= (t < a - WINDOW_MARGIN_S) | (t > b + WINDOW_MARGIN_S)
    return out


def frame_changes(prim0: Any, g0: Any, prim1: Any, g1: Any) -> dict[str, float]:
    """Per frame: max over time of the change of its generated position (m) or, for
    orientation-only frames, its rotation vector (rad), between two primitives."""
    from kinteach.primitive.frames import split_frames

    n = min(len(g0.t), len(g1.t))
    out = {}
    for frame, (pos, rot) in split_frames(prim0).items():
        idx = list(pos) if pos is not None else columns(rot, frame, "rotation")
        d = g1.mean[:n, idx] - g0.mean[:n, idx]
        out[frame] = float(np.max(np.linalg.norm(d, axis=1)))
    return out
