"""Demonstrations: one time series of named numeric columns per file.

Notation: t (T,) seconds from the demo's start; data (T, D) in the columns' units; mask (T,)
True where a teacher interacted (from run logs; None for plain files).
"""

from kinteach.demo.types import Demo

__all__ = ["Demo"]
