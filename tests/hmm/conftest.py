"""Fixtures for the HMM tests."""

from __future__ import annotations

import pytest
from hmm_demos import make_demos


@pytest.fixture
def demos():
    """Factory: ``demos(seed, **kw) -> [(t, X), ...]`` (see ``hmm_demos.make_demos``)."""
    return make_demos
