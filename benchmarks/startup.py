"""Start-up: ``kinteach run`` of a 0.1 s simulation against ``import mujoco, pinocchio``.

    python benchmarks/startup.py [--repeat 7] [--robot lwr4] [--controller impedance]

Both are run as fresh processes, interleaved, ``--repeat`` times, with bytecode caching on (an
inherited ``PYTHONDONTWRITEBYTECODE`` is dropped: without .pyc files every run compiles ~150
modules, ~0.3 s); the best wall time of each is the one least disturbed by other jobs. Prints
both times and their ratio (the target: at most 1.5, docs/DEVELOPING.md, start-up), the median
of the ratios of the pairs run one after the other (on a machine whose speed drifts, two bests
can come from different minutes; a pair shares one), and which heavy modules the run imported
(``-X importtime``: scipy's parts above all).
Not a test; exit status 0.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("scipy.interpolate", "scipy.linalg", "scipy.optimize", "scipy.special", "scipy.spatial")


ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--robot", default="lwr4")
    ap.add_argument("--controller", default="impedance")
    args = ap.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        run = [py, "-m", "kinteach", "run", "--robot", args.robot, "--primitive",
               str(ROOT / "primitives" / "pick.json"), "--controller", args.controller,
               "--duration", "0.1", "-o", str(Path(tmp) / "r.mcap"), "--force"]  # fmt: skip
        base = [py, "-c", "import mujoco, pinocchio"]
        wall(base)  # warm the file cache
        wall(run)
        tb, tr = [], []
        for _ in range(args.repeat):
            tb.append(wall(base))
            tr.append(wall(run))
        env = {**ENV, "PYTHONPROFILEIMPORTTIME": "1"}
        err = subprocess.run(run, env=env, capture_output=True, text=True).stderr
    imported = [m for m in HEAVY if f" {m}\n" in err]
    print(f"load average: {os.getloadavg()[0]:.2f}; best of {args.repeat}, wall time")
    print(f"import mujoco, pinocchio      {min(tb):6.3f} s")
    print(f"kinteach run (0.1 s, {args.controller}) {min(tr):6.3f} s")
    print(f"ratio                         {min(tr) / min(tb):6.2f}  (target <= 1.5)")
    pairs = statistics.median(r / b for r, b in zip(tr, tb, strict=True))
    print(f"median ratio of the pairs     {pairs:6.2f}")
    print(f"heavy modules the run imported: {', '.join(imported) or 'none'}")


if __name__ == "__main__":
    main()
