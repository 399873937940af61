"""Fixtures for the estimation tests (helpers in lwr_sim.py)."""

from __future__ import annotations

import pytest
from lwr_sim import Lwr, make_lwr


@pytest.fixture(scope="module")
def lwr() -> Lwr:
    import mujoco  # noqa: F401

    return make_lwr()
