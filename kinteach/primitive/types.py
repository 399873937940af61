"""The Primitive value."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from kinteach.hmm.model import HMM


@dataclass(frozen=True, slots=True)
class Primitive:
    """A learned motion primitive.

    Attributes:
        model: the HMM over [t, s]; time in seconds, then the dims in their units.
        dims: names of the D spatial dims, in the order of the model's means after time.
        frame: the robot frame the dims describe (``ee``, ``elbow``, ``r_hand`` ...).
        units: unit of each dim (``m``, ``rad``, ...).
        name: a human name.
        revision: 1 for a batch-learned primitive, parent's + 1 for each refinement.
        parent_sha256: content hash of the parent primitive (None for revision 1).
        provenance: what reproduces it (sources and their SHA-256, states, gaussians, eta, ...).
        content_sha256: hash of the file's content (set when loaded or saved; None in memory).
    """

    model: HMM
    dims: tuple[str, ...]
    frame: str = "ee"
    units: tuple[str, ...] = ()
    name: str = "primitive"
    revision: int = 1
    parent_sha256: str | None = None
    provenance: Mapping[str, Any] = field(default_factory=dict)
    content_sha256: str | None = None

    def __post_init__(self) -> None:
        dims = tuple(str(d) for d in self.dims)
        if len(dims) != self.model.n_dims:
            raise ValueError(f"Primitive.dims has {len(dims)} names for {self.model.n_dims} dims")
        if len(set(dims)) != len(dims):
            raise ValueError(f"Primitive.dims has duplicate names: {list(dims)}")
        units = tuple(str(u) for u in self.units) if self.units else ("",) * len(dims)
        if len(units) != len(dims):
            raise ValueError(f"Primitive.units has {len(units)} entries for {len(dims)} dims")
        if self.revision < 1:
            raise ValueError(f"Primitive.revision must be >= 1, got {self.revision}")
        object.__setattr__(self, "dims", dims)
        object.__setattr__(self, "units", units)
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))

    @property
    def time_axis(self) -> str:
        """The time axis it was learned on (``aligned``, ``scaled`` or ``raw``), from its
        provenance; ``raw`` for files that record none (written before kinteach 1.1) or an
        unreadable record."""
        time = self.provenance.get("time")
        mode = time.get("mode") if isinstance(time, Mapping) else None
        return mode if mode in ("aligned", "scaled", "raw") else "raw"
