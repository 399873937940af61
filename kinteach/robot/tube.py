"""robot.toml ``[tube]``: the refinement tube controller's frames and gains for a robot.

```toml
[tube]
frames = { torso = "orientation", r_hand = "pose" }  # the tube frames of every run: pose |
                                                      # position | orientation
position_frames = ["head"]                # under joint PD, never a tube frame
position_gains = [1500.0, 1500.0, 30.0]   # k0, kl [N/m], Fmax [N]: every frame's translation
orientation_gains = [100.0, 100.0, 3.0]   # k0, kl [Nm/rad], Fmax [Nm]: every frame's rotation
[tube.gains]                              # per frame, overriding the two above
torso = { orientation = [800.0, 1600.0, 3.0] }
```

Every key is optional. Without the table (a robot from the wild, e.g. example-robot-data) the
rule is :data:`FALLBACK`: no default tube frames (a run's tube frames are then its primitive's),
positions with Table II's hand gains, orientations with the hand's unless the frame is named
``torso`` or ``chest`` (the torso's) ([Lee2011] Table II; docs/design.md 3.5).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from kinteach.errors import InputError

Gains = tuple[float, float, float]  # (k0, kl, Fmax) of [Lee2011] eq. 8

KINDS = ("pose", "position", "orientation")
TUBE_KEYS = ("frames", "position_frames", "position_gains", "orientation_gains", "gains")
COMPONENTS = ("position", "orientation")

TABLE_II_POSITION: Gains = (1500.0, 1500.0, 30.0)  # elbow/hand position: N/m, N/m, N
TABLE_II_HAND_ORIENTATION: Gains = (100.0, 100.0, 3.0)  # Nm/rad, Nm/rad, Nm
TABLE_II_TORSO_ORIENTATION: Gains = (800.0, 1600.0, 3.0)  # Nm/rad, Nm/rad, Nm


@dataclass(frozen=True, slots=True)
class TubeDefaults:
    """A robot's tube frames and gains (robot.toml ``[tube]``; see the module docstring).

    Attributes:
        frames: the default tube frames, name -> kind (pose, position or orientation).
        position_frames: frames under joint PD (their joints leave the impedance).
        position_gains, orientation_gains: ``(k0, kl, Fmax)`` of every frame's component,
            N/m and N, or Nm/rad and Nm.
        gains: per frame, ``{"position" | "orientation": (k0, kl, Fmax)}`` overriding those.
    """

    frames: Mapping[str, str] = field(default_factory=dict)
    position_frames: tuple[str, ...] = ()
    position_gains: Gains = TABLE_II_POSITION
    orientation_gains: Gains = TABLE_II_HAND_ORIENTATION
    gains: Mapping[str, Mapping[str, Gains]] = field(default_factory=dict)

    def gains_for(self, frame: str, component: str) -> Gains:
        """``(k0, kl, Fmax)`` of a frame's ``"t"`` (translation) or ``"r"`` (rotation)."""
        comp = "position" if component == "t" else "orientation"
        own = self.gains.get(frame, {}).get(comp)
        if own is not None:
            return own
        return self.position_gains if comp == "position" else self.orientation_gains


FALLBACK = TubeDefaults(
    gains={f: {"orientation": TABLE_II_TORSO_ORIENTATION} for f in ("torso", "chest")}
)
"""The rule for a robot.toml without ``[tube]`` (module docstring)."""


def read_tube_table(doc: Any, fail: Callable[[str], InputError]) -> TubeDefaults:
    """Shape-check robot.toml's ``[tube]`` table; ``fail(message)`` makes the error (naming the
    file). Frame names are checked against the robot by the loader."""
    if not isinstance(doc, Mapping):
        raise fail("[tube] must be a table")
    for key in doc:
        if key not in TUBE_KEYS:
            raise fail(f"unknown key tube.{key}; allowed: {', '.join(TUBE_KEYS)}")
    frames = doc.get("frames", {})
    if not isinstance(frames, Mapping):
        raise fail('tube.frames must be a table of frame = "pose" | "position" | "orientation"')
    for f, kind in frames.items():
        if kind not in KINDS:
            raise fail(f"tube.frames.{f} = {kind!r}: use {', '.join(KINDS)}")
    pos = doc.get("position_frames", [])
    if not isinstance(pos, list) or not all(isinstance(f, str) for f in pos):
        raise fail(f"tube.position_frames = {pos!r}: must be a list of frame names")
    both = sorted(set(pos) & set(frames))
    if both:
        raise fail(f"tube frame {both[0]!r} is in both tube.frames and tube.position_frames")
    per_frame = doc.get("gains", {})
    if not isinstance(per_frame, Mapping):
        raise fail("tube.gains must be a table of frame = {position = [...], orientation = [...]}")
    gains: dict[str, dict[str, Gains]] = {}
    for f, comps in per_frame.items():
        if not isinstance(comps, Mapping):
            raise fail(f"tube.gains.{f} must be a table {{position = [k0, kl, Fmax], "
                       "orientation = [k0, kl, Fmax]}")  # fmt: skip
        for c, v in comps.items():
            if c not in COMPONENTS:
                raise fail(f"unknown key tube.gains.{f}.{c}; allowed: {', '.join(COMPONENTS)}")
            gains.setdefault(str(f), {})[c] = _gains(v, f"tube.gains.{f}.{c}", fail)
    return TubeDefaults(
        frames={str(f): str(k) for f, k in frames.items()},
        position_frames=tuple(pos),
        position_gains=_gains(
            doc.get("position_gains", TABLE_II_POSITION), "tube.position_gains", fail
        ),  # fmt: skip
        orientation_gains=_gains(
            doc.get("orientation_gains", TABLE_II_HAND_ORIENTATION), "tube.orientation_gains", fail
        ),  # fmt: skip
        gains=gains,
    )


def _gains(v: Any, where: str, fail: Callable[[str], InputError]) -> Gains:
    ok = isinstance(v, list | tuple) and len(v) == 3
    ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    ok = ok and all(math.isfinite(float(x)) and float(x) > 0.0 for x in v)
    if not ok:
        raise fail(f"{where} = {v!r}: must be [k0, kl, Fmax], three finite numbers > 0")
    return (float(v[0]), float(v[1]), float(v[2]))


def check_tube_frames(tube: TubeDefaults, known: Mapping[str, str], links: Any, where: Any) -> None:
    """Every frame ``[tube]`` names is a frame of the robot (``known``) or a link, else an
    InputError naming the key and the file ``where``."""
    named = [("tube.frames", f) for f in tube.frames]
    named += [("tube.position_frames", f) for f in tube.position_frames]
    named += [("tube.gains", f) for f in tube.gains]
    for key, f in named:
        if f not in known and f not in links:
            raise InputError(
                f"{key}: unknown frame {f!r}; frames: {', '.join(known) or '(none)'}", path=where
            )
