"""Shared fixtures of the control tests."""

from __future__ import annotations

DT = 1e-3  # s, the control period of the simulated loops
