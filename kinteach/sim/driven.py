"""A frame a run drives from a primitive (``kinteach.sim.setup`` and ``kinteach.sim.multiframe``
make them)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class DrivenFrame:
    """A frame driven by a primitive: its name, pin frame id and the reference (x_d, v_d, a_d)."""

    name: str
    fid: int
    primitive: Any  # kinteach.primitive.Primitive
    reference: Any  # kinteach.control.reference.CartesianReference
    role: str  # "ee" or "nullspace"
    duration_s: float
