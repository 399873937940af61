"""kinteach.sim.setup: the reference's generation method (``RunConfig.method``, ``run --method``;
docs/design.md 4.2) and the run log's record of it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinteach.errors import InputError
from kinteach.sim.config import RunConfig
from kinteach.sim.setup import prepare

DIFFERENT_M = 1e-4  # m: the two methods' references differ by more than this somewhere


def _setup(prim, method: str):
    return prepare(RunConfig(robot="lwr4", primitive=prim, controller="position", method=method))


def test_duration_method_gives_another_reference_and_is_recorded(recipes) -> None:
    """The same primitive generates a different reference with ``method = "duration"``
    ([Saveriano2015] III-A) than with the default continuous method ([Lee2011] IV-B); both
    start at the primitive's start, and the log's configuration names the method and the
    primitive's time axis."""
    p0 = recipes.home_ee_position()
    prim = recipes.line_primitive(p0, p0 + np.array([0.0, 0.1, 0.05]))
    a, b = _setup(prim, "continuous"), _setup(prim, "duration")
    ra, rb = a.driven[0].reference, b.driven[0].reference
    n = min(len(ra.grid()), len(rb.grid()))
    Xa, Xb = ra.table[0][:n], rb.table[0][:n]  # (n, 3) m
    assert np.max(np.linalg.norm(Xa - Xb, axis=1)) > DIFFERENT_M
    assert np.allclose(Xa[0], Xb[0], atol=5e-3)
    for s, method in ((a, "continuous"), (b, "duration")):
        cfg = json.loads(s.metadata["config"])
        assert cfg["method"] == method
        assert cfg["primitives"][0]["time_axis"] == prim.time_axis


def test_unknown_method_and_multiframe_duration_are_refused(recipes) -> None:
    """An unknown method is a ValueError naming the allowed ones; the duration method with the
    tube controller (multi-frame references) is an InputError saying what applies."""
    with pytest.raises(ValueError, match="continuous"):
        RunConfig(robot="lwr4", primitive="p.json", method="phase")
    p0 = recipes.home_ee_position("justin19", "r_hand")
    prim = recipes.line_primitive(p0, p0 + 0.05, frame="r_hand")
    with pytest.raises(InputError, match="single-frame"):
        prepare(RunConfig(robot="justin19", primitive=prim, controller="tube", method="duration"))
