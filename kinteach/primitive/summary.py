"""A plain-data summary of a primitive: what ``kinteach show`` prints."""

from __future__ import annotations

from typing import Any

import numpy as np

from kinteach.hmm import duration
from kinteach.primitive.types import Primitive


def primitive_summary(prim: Primitive) -> dict[str, Any]:
    """Parameters and lineage as JSON-ready data (per-state temporal and spatial means)."""
    m = prim.model
    mu, Sigma = m.state_gaussians()  # (N, 1+D), (N, 1+D, 1+D)
    states = []
    for i in range(m.n_states):
        states.append(
            {
                "state": i,
                "t_mean_s": float(mu[i, 0]),
                "t_std_s": float(np.sqrt(Sigma[i, 0, 0])),
                "mean": [float(v) for v in mu[i, 1:]],
                "std": [float(v) for v in np.sqrt(np.diag(Sigma[i])[1:])],
                "a_stay": float(m.transition[i, i]),
            }
        )
    return {
        "name": prim.name,
        "revision": prim.revision,
        "content_sha256": prim.content_sha256,
        "parent_sha256": prim.parent_sha256,
        "frame": prim.frame,
        "dims": list(prim.dims),
        "units": list(prim.units),
        "states": m.n_states,
        "gaussians": m.n_gaussians,
        "sample_period_s": m.dt,
        "duration_s": float(duration(m)),
        "time_axis": prim.time_axis,
        "blend": m.blend,
        "provenance": dict(prim.provenance),
        "state_table": states,
    }
