"""One motion demonstrated with different timing: the set that checks temporal alignment.

An S-shaped path in 3-D (0.4 m along x, a full period of 0.12 m sideways in y, a 0.15 m bump in
z) followed with a minimum-jerk progress ``p = 10 w^3 - 15 w^4 + 6 w^5`` of a warped phase
``w = s + a sin(pi s) s (1 - s) 4 / pi`` (``s = t / T``, ``|a| <= 0.25`` drawn per demo: the
speed peaks early or late), durations spread evenly over ``T0 (1 +- spread)``, and white sensor
noise. ``benchmarks/reproduction.py`` and ``tests/hmm/test_reproduction.py`` learn from it.
"""

from __future__ import annotations

import numpy as np


def warped_s_demos(
    count: int = 5,
    *,
    seed: int = 0,
    dt: float = 0.01,
    duration: float = 8.0,
    spread: float = 0.2,
    noise_std: float = 0.001,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` demos ``(t (T,) [s], X (T, 3) [m])`` of the S-shaped motion.

    Args:
        seed: the warps' and the noise's generator seed. dt: sample period [s].
        duration: T0 [s]; the demos last ``T0 (1 - spread)`` to ``T0 (1 + spread)``.
        noise_std: white sensor noise per axis [m].
    """
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        T = duration * (1.0 + spread * (2.0 * k / max(count - 1, 1) - 1.0))
        t = np.arange(0.0, T + 1e-9, dt)
        s = t / T
        a = rng.uniform(-0.25, 0.25)
        w = s + a * np.sin(np.pi * s) * s * (1 - s) * 4 / np.pi  # monotone for |a| < 0.3
        p = 10 * w**3 - 15 * w**4 + 6 * w**5
        X = np.column_stack([0.4 * p, 0.12 * np.sin(2 * np.pi * p), 0.1 + 0.15 * np.sin(np.pi * p)])
        out.append((t, X + rng.normal(0.0, noise_std, X.shape)))
    return out
