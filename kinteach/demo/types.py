"""The Demo value: what every reader returns and every learner takes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class Demo:
    """One demonstration.

    Attributes:
        t: (T,) sample times in seconds, strictly increasing (as read; learners subtract t[0]).
        data: (T, D) samples, one column per entry of ``columns``.
        columns: the D column names, in order.
        source: the file it came from (for messages and provenance).
        mask: (T,) bool, True where a teacher was interacting, or None when unknown.
    """

    t: np.ndarray
    data: np.ndarray
    columns: tuple[str, ...]
    source: str = "<memory>"
    mask: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        data = np.asarray(self.data, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"Demo.t must be 1-D, got shape {t.shape}")
        if data.ndim != 2 or data.shape[0] != t.shape[0]:
            raise ValueError(f"Demo.data must be (T={t.shape[0]}, D), got shape {data.shape}")
        if data.shape[1] != len(self.columns):
            raise ValueError(
                f"Demo.columns has {len(self.columns)} names for {data.shape[1]} data columns"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "columns", tuple(self.columns))
        if self.mask is not None:
            mask = np.asarray(self.mask, dtype=bool)
            if mask.shape != t.shape:
                raise ValueError(f"Demo.mask must be (T={t.shape[0]},), got shape {mask.shape}")
            object.__setattr__(self, "mask", mask)

    @property
    def duration(self) -> float:
        """t[-1] - t[0] in seconds."""
        return float(self.t[-1] - self.t[0])

    def select(self, columns: tuple[str, ...]) -> Demo:
        """The demo restricted to ``columns`` (in that order); KeyError names a missing one."""
        idx = [self.columns.index(c) for c in columns]
        return Demo(self.t, self.data[:, idx], tuple(columns), self.source, self.mask)
