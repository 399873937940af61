"""The named robots of example-robot-data, measured: DoF, meshes, load time, real-time factor,
tracking error per controller and the estimate of a 10 N push (the README's table).

    python benchmarks/named_robots.py [NAME ...]

Uses the primitive and push of tests/sim/test_named_runs.py (a 4.3 cm move over 3 s; 10 N at
the ee from 0.5 to 2.5 s under position control). Prints one Markdown row per robot.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "sim"))

import test_named_runs as named

from kinteach.robot import load_robot


def row(name: str, push: Path) -> str:
    t0 = time.perf_counter()
    robot = load_robot(name)
    robot.mujoco()
    load_s = time.perf_counter() - t0
    kinds = Counter(
        s.mesh.suffix.lower().lstrip(".")
        for link in robot.urdf.links.values()
        for s in (*link.visuals, *link.collisions)
        if s.kind == "mesh"
    )
    meshes = ", ".join(f"{n} {k.upper()}" for k, n in sorted(kinds.items())) or "none"
    errs, rtf = [], []
    for c in ("position", "impedance", "ttc"):
        s = named._run(name, c).summary
        errs.append(f"{s['frames']['ee']['error_max_m'] * 1e3:.2f}")
        rtf.append(s["realtime_factor"])
    log = named._Wrenches()
    named._run(name, "position", teach=str(push), log=log)
    t, F = np.asarray(log.t), np.asarray(log.f)
    f = np.linalg.norm(F[(t > 1.0) & (t < 2.4)], axis=1).mean()
    return (
        f"| {name} | {robot.nq} | {meshes} | {load_s:.2f} s | "
        f"{min(rtf):.0f}-{max(rtf):.0f}x | {' / '.join(errs)} mm | {f:.2f} N |"
    )


def main() -> None:
    import tempfile

    names = sys.argv[1:] or list(named.NAMED)
    with tempfile.TemporaryDirectory() as d:
        push = Path(d) / "push.toml"
        push.write_text(
            'name = "10 N push"\n[[force]]\nframe = "ee"\nstart = 0.5\nstop = 2.5\n'
            'direction = [0.0, 0.0, -1.0]\nmagnitude = 10.0\nprofile = "step"\n'
        )
        for n in names:
            print(row(n, push), flush=True)


if __name__ == "__main__":
    main()
