"""Small value checks shared by the file readers (teach scripts, scenes, robot.toml)."""

from __future__ import annotations

import math


def is_finite_number(v: object) -> bool:
    """True for an int or float (not a bool) that is finite as a float (``10**400`` is not)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond the float range
        return False
