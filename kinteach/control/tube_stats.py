"""The tube controller's bookkeeping: the statistics of ``summary()["tube"]`` and the telemetry.

Every :data:`~kinteach.control.tube_controller.STATS_EVERY` steps a sample per frame of its
deviation from ``FK(q_d)`` and its radius; ``summary()["tube"][frame]`` holds
``inside_share`` (share of samples with every component within its radius), ``samples``,
``over_radius_max`` (largest deviation / radius), and per component ``inside_share_t``,
``deviation_max_m``, ``radius_min_m`` (translation) and ``inside_share_r``,
``deviation_max_rad``, ``radius_min_rad`` (rotation). An infinite radius (no wall) is None.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from kinteach.control.tube_wrench import FrameDeviation, TubeFrame

NO_WALL_M = 1e6  # logged translation radius of a frame without a wall (delta = inf), m
INSIDE_SLACK = 1e-9  # relative: a deviation equal to the radius counts as inside


class _ComponentStats:
    """Running count inside, largest deviation and smallest radius of one frame component."""

    __slots__ = ("max_dev", "min_radius", "n_in")

    def __init__(self) -> None:
        self.n_in, self.max_dev, self.min_radius = 0, 0.0, math.inf

    def add(self, dev: float, radius: float) -> bool:
        """Count one sample (m or rad); True when it is inside its radius."""
        ok = dev <= radius * (1.0 + INSIDE_SLACK)
        self.n_in += ok
        self.max_dev = max(self.max_dev, dev)
        self.min_radius = min(self.min_radius, radius)
        return ok


class _FrameStats:
    """Running counts and extremes of one frame's samples."""

    __slots__ = ("n", "n_in", "over", "r", "t")

    def __init__(self) -> None:
        self.n = self.n_in = 0
        self.over = 0.0  # largest deviation / radius
        self.t, self.r = _ComponentStats(), _ComponentStats()


class TubeStatistics:
    """The samples of a run's tube frames (see the module docstring)."""

    def __init__(self, frames: list[TubeFrame]) -> None:
        self.frames = frames
        self.reset()

    def reset(self) -> None:
        self._stats = [_FrameStats() for _ in self.frames]

    def sample(self, devs: list[FrameDeviation]) -> None:
        """Count one sample of every frame's deviations ``devs`` (frame order)."""
        for fr, st, dv in zip(self.frames, self._stats, devs, strict=True):
            inside = True
            st.n += 1
            for has, comp, e, r in ((fr.gains_t is not None, st.t, dv.e_t, dv.d_t),
                                    (fr.gains_r is not None, st.r, dv.theta, dv.d_r)):  # fmt: skip
                if has:
                    inside &= comp.add(e, r)
                    if r > 0.0:
                        st.over = max(st.over, e / r)
            st.n_in += inside

    def summary(self) -> dict[str, Any]:
        """``{"tube": {frame: {...}}}`` (see the module docstring)."""
        out = {}
        for fr, st in zip(self.frames, self._stats, strict=True):
            n = max(st.n, 1)
            d: dict[str, Any] = {
                "inside_share": round(st.n_in / n, 6),
                "samples": st.n,
                "over_radius_max": _num(st.over),
            }
            if fr.gains_t is not None:
                d.update(
                    inside_share_t=round(st.t.n_in / n, 6),
                    deviation_max_m=_num(st.t.max_dev),
                    radius_min_m=_num(st.t.min_radius),
                )
            if fr.gains_r is not None:
                d.update(
                    inside_share_r=round(st.r.n_in / n, 6),
                    deviation_max_rad=_num(st.r.max_dev),
                    radius_min_rad=_num(st.r.min_radius),
                )
            out[fr.name] = d
        return {"tube": out}


def telemetry(
    frames: list[TubeFrame], devs: list[FrameDeviation], k: int, q_d: np.ndarray
) -> Mapping[str, Any]:
    """``q_ref``, ``ref`` {frame: (p_d, R_d)} and ``tube`` {frame: (dev_t, radius_t, dev_r,
    radius_r)} at step ``k``, m and rad. An orientation-only frame has dev_t = radius_t = 0
    (``/tube`` needs a translation pair), a position-only frame dev_r = radius_r = None. An
    infinite radius (no tube wall) is logged as None for rotations and as :data:`NO_WALL_M`
    for translations (the log's JSON has no inf, and its translation radius must be a
    number)."""
    ref = {fr.name: (fr.P_d[k].tolist(), fr.R_d[k]) for fr in frames}  # p_d: a list of 3
    tube = {}
    for fr, dv in zip(frames, devs, strict=True):
        has_t, has_r = fr.gains_t is not None, fr.gains_r is not None
        rt = (dv.d_t if math.isfinite(dv.d_t) else NO_WALL_M) if has_t else 0.0
        rr = (dv.d_r if math.isfinite(dv.d_r) else None) if has_r else None
        tube[fr.name] = (dv.e_t if has_t else 0.0, rt, dv.theta if has_r else None, rr)
    return {"q_ref": q_d, "ref": ref, "tube": tube}


def _num(v: float) -> float | None:
    """A JSON-safe float (None for inf, the radius of a frame without a tube wall)."""
    return float(v) if math.isfinite(v) else None
