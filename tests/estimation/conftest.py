"""Fixtures for the estimation tests (helpers in lwr_sim.py)."""

from __future__ import annotations

import pytest
from lwr_sim import Lwr, make_lwr


@pytest.fixture(scope="module")
def lwr() -> Lwr:
    pytest.importorskip("mujoco")
    return make_lwr()
