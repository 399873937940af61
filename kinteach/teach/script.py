"""Teach scripts (docs/design.md 3.4): parse and validate the TOML into frozen values.

```toml
name = "55 N step at the right elbow"
[[force]]    frame, point?, start?, stop?, direction, magnitude, profile?, ramp?, filter?
[[guide]]    frame, start?, stop?, target | offset, stiffness, damping?, max_force, ramp?,
             escalate?, escalate_above?, escalate_max?
```
Bounds (anything outside is an ``InputError`` naming the key): forces and ``max_force`` in
[0, 500] N (``FORCE_BOUND``, a strong human push); stiffness in [0, 1e5] N/m; damping in
[0, 1e4] N s/m; times in [0, 1e5] s with start < stop; points and targets within 100 m; filter
order 1 or 2 and cutoff in (0, 1000] Hz; escalation rate in [0, 1e4] N/s. Directions are
normalised; a zero direction is an error. See ``kinteach.teach.profile`` (force shapes, the
filter convention) and ``kinteach.teach.guide`` (the guide's force law and escalation).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import cast

from kinteach.limits import MAX_TEACH_ENTRIES, check_count
from kinteach.teach.fields import Table, read_toml
from kinteach.teach.profile import DEFAULT_RAMP_S, PROFILES, FilterSpec, ForceProfile

FORCE_BOUND = 500.0  # N, largest scripted force / guide bound / escalated bound
STIFFNESS_BOUND = 1e5  # N/m
DAMPING_BOUND = 1e4  # N s/m
TIME_BOUND = 1e5  # s
POSITION_BOUND = 100.0  # m, |coordinate| of points, targets and offsets
CUTOFF_BOUND = 1000.0  # Hz
ESCALATE_BOUND = 1e4  # N/s
DEFAULT_GUIDE_RAMP_S = 0.3  # s, guide fade in/out when ``ramp`` is not given
DEFAULT_ESCALATE_ABOVE_M = 0.01  # m, error above which an escalating teacher pushes harder


@dataclass(frozen=True, slots=True)
class ForceSpec:
    """A scripted force F m(t) u at ``point`` of ``frame``.

    Attributes:
        frame: robot frame (robot.toml [frames]) or URDF link name.
        point: (3,) offset of the application point in that frame, m.
        direction: (3,) unit vector u, world frame.
        profile: the unfiltered magnitude m(t), N.
        filter: low-pass on the command, or None.
    """

    frame: str
    point: tuple[float, float, float]
    direction: tuple[float, float, float]
    profile: ForceProfile
    filter: FilterSpec | None = None

    @property
    def start(self) -> float:
        return self.profile.start

    @property
    def stop(self) -> float | None:
        return self.profile.stop

    @property
    def magnitude(self) -> float:
        return self.profile.amplitude


@dataclass(frozen=True, slots=True)
class GuideSpec:
    """A teacher's hand: a spring-damper pulling the origin of ``frame`` (see teach.guide).

    Attributes:
        frame: robot frame or URDF link name; the hand holds its origin.
        start, stop: active window, s (stop None: to the end of the run).
        target: (3,) world point, m, or None when ``offset`` is given.
        offset: (3,) displacement of the frame's reference position, m, or None.
        stiffness: K, N/m. damping: D, N s/m. max_force: bound on |f|, N.
        ramp: raised-cosine fade in after start and out before stop, s.
        escalate: rate at which the teacher's firmness grows while the error stays large, N/s
            (0: off). escalate_above: that error, m. escalate_max: largest bound reached, N.
    """

    frame: str
    start: float
    stop: float | None
    target: tuple[float, float, float] | None
    offset: tuple[float, float, float] | None
    stiffness: float
    damping: float
    max_force: float
    ramp: float = DEFAULT_GUIDE_RAMP_S
    escalate: float = 0.0
    escalate_above: float = DEFAULT_ESCALATE_ABOVE_M
    escalate_max: float = FORCE_BOUND


@dataclass(frozen=True, slots=True)
class TeachScript:
    """A parsed teach script: scripted forces and guiding hands."""

    name: str
    forces: tuple[ForceSpec, ...] = ()
    guides: tuple[GuideSpec, ...] = ()

    @property
    def frames(self) -> tuple[str, ...]:
        """The frames this script acts on, in order of first use."""
        seen = dict.fromkeys([f.frame for f in self.forces] + [g.frame for g in self.guides])
        return tuple(seen)


FORCE_KEYS = (
    "frame",
    "point",
    "start",
    "stop",
    "direction",
    "magnitude",
    "profile",
    "ramp",
    "filter",
)
GUIDE_KEYS = (
    "frame",
    "start",
    "stop",
    "target",
    "offset",
    "stiffness",
    "damping",
    "max_force",
    "ramp",
    "escalate",
    "escalate_above",
    "escalate_max",
)
TOP_KEYS = ("name", "description", "force", "guide")


def load_teach_script(path: str | Path, frames: Collection[str] | None = None) -> TeachScript:
    """Read and validate a teach script.

    Args:
        path: the TOML file.
        frames: the frame names the robot offers (semantic frames and link names); when given,
            a script naming another frame is an error that lists them.

    Raises:
        InputError: naming the file and the key, e.g.
            ``teach.toml: force[0].magnitude: must be a number in [0, 500] N, got -3``.
    """
    doc = read_toml(path)
    entries = sum(len(v) for k in ("force", "guide") if isinstance(v := doc.get(k), list))
    check_count(entries, MAX_TEACH_ENTRIES, "[[force]] and [[guide]] entries", path)
    top = Table(doc, "", path)
    name = top.string("name", Path(path).stem)
    top.string("description", "")
    forces = tuple(_force(t, frames) for t in top.tables("force"))
    guides = tuple(_guide(t, frames) for t in top.tables("guide"))
    top.finish(TOP_KEYS)
    return TeachScript(name=name, forces=forces, guides=guides)


def _frame(t: Table, frames: Collection[str] | None) -> str:
    frame = t.string("frame")
    if frames is not None and frame not in frames:
        t.fail(t.key("frame"), f"unknown frame {frame!r}; allowed: {', '.join(sorted(frames))}")
    return frame


def _window(t: Table) -> tuple[float, float | None]:
    start = t.number("start", 0.0, lo=0.0, hi=TIME_BOUND, unit="s")
    stop = t.number("stop", lo=0.0, hi=TIME_BOUND, unit="s", required=False)
    if stop is not None and stop <= start:  # type: ignore[operator]
        t.fail(t.key("stop"), f"must be after start ({start:g} s), got {stop:g}")
    return start, stop  # type: ignore[return-value]


def _unit(t: Table, name: str) -> tuple[float, float, float]:
    if not t.has(name):
        t.fail(t.key(name), "is required")
    v = t.vector(name, bound=1e6)
    n = math.sqrt(sum(x * x for x in v))  # type: ignore[union-attr]
    if n < 1e-9:
        t.fail(t.key(name), f"must be a non-zero vector, got {list(v)}")  # type: ignore[arg-type]
    return tuple(x / n for x in v)  # type: ignore[return-value, union-attr]


def _force(t: Table, frames: Collection[str] | None) -> ForceSpec:
    frame = _frame(t, frames)
    point = t.vector("point", (0.0, 0.0, 0.0), bound=POSITION_BOUND, unit="m")
    start, stop = _window(t)
    direction = _unit(t, "direction")
    F = t.number("magnitude", lo=0.0, hi=FORCE_BOUND, unit="N")
    kind = t.string("profile", "step", choices=PROFILES)
    if kind != "ramp" and t.has("ramp"):
        t.fail(t.key("ramp"), f'only applies to profile = "ramp" (this one is {kind!r})')
    ramp = t.number("ramp", DEFAULT_RAMP_S, lo=0.0, lo_open=True, hi=TIME_BOUND, unit="s")
    if kind == "pulse" and stop is None:
        t.fail(t.key("stop"), 'is required for profile = "pulse"')
    if kind == "ramp" and stop is not None and 2 * ramp > stop - start:  # type: ignore[operator]
        t.fail(
            t.key("ramp"),
            f"must be at most (stop - start) / 2 = {(stop - start) / 2:g} s, got {ramp:g}",
        )
    filt = None
    ft = t.table("filter")
    if ft is not None:
        order = ft.integer("order", choices=(1, 2))
        cutoff = ft.number("cutoff_hz", lo=0.0, lo_open=True, hi=CUTOFF_BOUND, unit="Hz")
        ft.finish(("order", "cutoff_hz"))
        filt = FilterSpec(order, cutoff)  # type: ignore[arg-type]
    t.finish(FORCE_KEYS)
    profile = ForceProfile(kind, F, start, stop, ramp)  # type: ignore[arg-type]
    return ForceSpec(frame, point, direction, profile, filt)  # type: ignore[arg-type]


def _guide(t: Table, frames: Collection[str] | None) -> GuideSpec:
    frame = _frame(t, frames)
    start, stop = _window(t)
    target = t.vector("target", bound=POSITION_BOUND, unit="m")
    offset = t.vector("offset", bound=POSITION_BOUND, unit="m")
    if (target is None) == (offset is None):
        t.fail(t.key("target"), "give exactly one of target (a world point) or offset")
    K = t.number("stiffness", lo=0.0, hi=STIFFNESS_BOUND, unit="N/m")
    D = t.number("damping", 0.0, lo=0.0, hi=DAMPING_BOUND, unit="N s/m")
    Fmax = t.number("max_force", lo=0.0, hi=FORCE_BOUND, unit="N")
    ramp = t.number("ramp", DEFAULT_GUIDE_RAMP_S, lo=0.0, hi=TIME_BOUND, unit="s")
    if stop is not None and 2 * ramp > stop - start:  # type: ignore[operator]
        t.fail(
            t.key("ramp"),
            f"must be at most (stop - start) / 2 = {(stop - start) / 2:g} s, got {ramp:g}",
        )
    rate = t.number("escalate", 0.0, lo=0.0, hi=ESCALATE_BOUND, unit="N/s")
    above = t.number(
        "escalate_above", DEFAULT_ESCALATE_ABOVE_M, lo=0.0, hi=POSITION_BOUND, unit="m"
    )
    top = t.number("escalate_max", FORCE_BOUND, lo=0.0, hi=FORCE_BOUND, unit="N")
    if top < Fmax:  # type: ignore[operator]
        t.fail(t.key("escalate_max"), f"must be >= max_force ({Fmax:g} N), got {top:g}")
    t.finish(GUIDE_KEYS)
    return GuideSpec(  # type: ignore[arg-type]
        frame=frame,
        start=start,
        stop=stop,
        target=cast("tuple[float, float, float] | None", target),  # length 3, checked above
        offset=offset,  # type: ignore[arg-type]
        stiffness=K,
        damping=D,
        max_force=Fmax,
        ramp=ramp,  # type: ignore[arg-type]
        escalate=rate,
        escalate_above=above,
        escalate_max=top,  # type: ignore[arg-type]
    )
