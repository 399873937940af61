"""Realistic point-to-point demos made with a seeded rng, for the HMM tests (unique module
name: pytest imports test helpers by basename)."""

from __future__ import annotations

import numpy as np

DT = 0.01  # s


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def make_demos(
    seed: int,
    n_demos: int = 4,
    samples: int = 300,
    dims: int = 3,
    goal_spread: float = 0.01,
    noise: float = 5e-4,
    constant_dim: bool = False,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Minimum-jerk reaches start -> goal [m] with a via bump, varied speed, sensor noise."""
    rng = np.random.default_rng(seed)
    start = np.array([0.4, -0.2, 0.3, 0.1, 0.0, 0.2])[:dims]
    goal = np.array([0.5, 0.2, 0.1, -0.1, 0.3, 0.0])[:dims]
    out = []
    for _ in range(n_demos):
        T = int(samples * (1.0 + 0.1 * rng.standard_normal()))
        s = np.linspace(0.0, 1.0, T)[:, None]
        g = goal + goal_spread * rng.standard_normal(dims)
        bump = 0.05 * rng.normal(1.0, 0.1) * np.sin(np.pi * s)
        X = start + _min_jerk(s) * (g - start) + bump + noise * rng.standard_normal((T, dims))
        if constant_dim:
            X[:, -1] = 0.25
        t = 2.0 + np.arange(T) * DT  # not starting at 0: learn shifts each t
        out.append((t, X))
    return out
