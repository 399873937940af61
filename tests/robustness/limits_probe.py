"""Measure one limit case in a fresh process: ``python limits_probe.py CASE`` prints JSON
(case, CPU seconds, peak RSS in MB, result). Used by test_rb_limits.py and docs/limits.md."""

from __future__ import annotations

import json
import resource
import sys
import time

import numpy as np

from kinteach.demo.types import Demo
from kinteach.errors import InputError
from kinteach.primitive.ops import generate_primitive, learn_primitive, refine_primitive


def demo(
    case: str,
    T: int = 500,
    D: int = 3,
    scale: float = 1.0,
    const: bool = False,
    dup: bool = False,
    seed: int = 0,
) -> Demo:
    """(T, D) smooth demo with 1e-3 relative noise; dim 0 constant or dim 1 = dim 0 on request."""
    t = np.arange(T) * 0.01
    s = t / t[-1]
    X = np.stack([np.sin((k + 1) * s) + 0.3 * k for k in range(D)], axis=1) * scale
    X += np.random.default_rng(seed).normal(scale=1e-3 * scale, size=X.shape)
    if const:
        X[:, 0] = 0.25 * scale
    if dup:
        X[:, 1] = X[:, 0]
    return Demo(t, X, tuple(f"d{k}" for k in range(D)), source=f"{case}.csv")


CASES = {
    "100k": lambda c: ([demo(c, T=100_000)], 7),
    "50states": lambda c: ([demo(c, T=2000, seed=i) for i in range(3)], 50),
    "20dims": lambda c: ([demo(c, T=1000, D=20, seed=i) for i in range(3)], 7),
    "const": lambda c: ([demo(c, const=True, seed=i) for i in range(3)], 7),
    "dup": lambda c: ([demo(c, dup=True, seed=i) for i in range(3)], 7),
    "tiny": lambda c: ([demo(c, scale=1e-6, seed=i) for i in range(3)], 7),
    "huge": lambda c: ([demo(c, scale=1e4, seed=i) for i in range(3)], 7),
    "eta0": lambda c: ([demo(c, seed=i) for i in range(3)], 7),
    "eta1": lambda c: ([demo(c, seed=i) for i in range(3)], 7),
}


def run(case: str) -> str:
    ds, n_states = CASES[case](case)
    prim, rep = learn_primitive(ds, n_states=n_states)
    traj = generate_primitive(prim)
    extra = ""
    if case.startswith("eta"):
        eta = float(case[3:])
        new, _ = refine_primitive(prim, demo(case, seed=9), eta=eta, window="all")
        change = np.abs(np.array(new.model.means) - np.array(prim.model.means)).max()
        extra = f"; refine eta={eta}: max |mean change| {change:.3g}"
    span = max(float(np.abs(ds[0].data).max()), 1e-30)
    err = float(np.abs(traj.mean[-1] - ds[0].data[-1]).max()) / span
    return (
        f"ok: {rep.iterations} EM iterations, converged {rep.converged}, relative goal error "
        f"{err:.3g}, max std {np.sqrt(traj.var.max()):.3g}{extra}"
    )


if __name__ == "__main__":
    name = sys.argv[1]
    t0 = time.process_time()
    try:
        out = run(name)
    except InputError as e:
        out = f"InputError: {e}"
    cpu = time.process_time() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        json.dumps(
            {"case": name, "cpu_s": round(cpu, 2), "peak_rss_mb": round(rss), "result": out[:300]}
        )
    )
