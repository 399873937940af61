"""The view of a rendered run: a free camera (azimuth, elevation, distance, look-at point)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from kinteach.errors import InputError


@dataclass(frozen=True, slots=True)
class Camera:
    """A MuJoCo free camera.

    Attributes:
        azimuth: deg about the world z axis (0: looking along +x); None = side-on to the
            teacher's mean horizontal force, so its arrows are seen along their length
            (``kinteach.render.draw.default_azimuth``; 135 deg in a run without one).
        elevation: deg (negative: looking down).
        distance: m from the look-at point.
        lookat: world point [m] the camera looks at; None = the middle of the robot's reach
            and its reference path (``kinteach.render.draw.default_lookat``).
    """

    azimuth: float | None = None
    elevation: float = -30.0
    distance: float = 2.2
    lookat: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        az = () if self.azimuth is None else (self.azimuth,)
        vals = (*az, self.elevation, self.distance, *(self.lookat or ()))
        if not all(math.isfinite(v) for v in vals):
            raise InputError(f"--camera: values must be finite, got {vals}")
        if not -90.0 <= self.elevation <= 90.0:
            raise InputError(f"--camera: elevation must be in [-90, 90] deg, got {self.elevation}")
        if not 0.05 <= self.distance <= 100.0:
            raise InputError(f"--camera: distance must be in [0.05, 100] m, got {self.distance}")

    @classmethod
    def parse(cls, text: str | None) -> Camera:
        """``AZ,EL,DIST`` or ``AZ,EL,DIST,X,Y,Z`` (deg, deg, m, m); None = the default."""
        if text is None:
            return cls()
        try:
            v = [float(p) for p in text.split(",")]
        except ValueError:
            v = []
        if len(v) not in (3, 6):
            raise InputError(
                f"--camera expects AZ,EL,DIST or AZ,EL,DIST,X,Y,Z (deg, deg, m), got {text!r}"
            )
        return cls(v[0], v[1], v[2], tuple(v[3:]) if len(v) == 6 else None)  # type: ignore[arg-type]


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` in pixels (16..4096 each) as (width, height)."""
    w, sep, h = text.lower().partition("x")
    if not (sep and w.isdigit() and h.isdigit() and 16 <= int(w) <= 4096 and 16 <= int(h) <= 4096):
        raise InputError(
            f"--size expects WxH with 16..4096 pixels each, e.g. 640x480, got {text!r}"
        )
    return int(w), int(h)
