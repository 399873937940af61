"""Fixtures of the retarget tests: the robot and its default mapping."""

from __future__ import annotations

import pytest

from kinteach.retarget import load_mapping
from kinteach.robot import load_robot


@pytest.fixture(scope="session")
def justin():
    return load_robot("justin19")


@pytest.fixture(scope="session")
def mapping(justin):
    return load_mapping(None, justin)
