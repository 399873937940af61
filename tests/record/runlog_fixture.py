"""A small, fully deterministic run written through every RunLogWriter method."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from kinteach.record import RunLogWriter, open_run_log

NAMES = [f"a{i}" for i in range(1, 8)]
URDF = "<robot name='tiny'><link name='base'/></robot>"
META = {"robot": "lwr4", "frame": "ee", "primitive_sha256": "ab" * 32}
DT = 0.01
STEPS = 300  # 3 s of sim time
PUSH = (1.0, 2.0)  # s, interaction window of the elbow push


def write_run(target: str | Path | BinaryIO, steps: int = STEPS, **kw: Any) -> None:
    """Write the reference run: every topic each step, interaction at the elbow in PUSH."""
    with open_run_log(target, metadata=META, urdf_text=URDF, **kw) as w:
        write_steps(w, steps)
        w.summary({"status": "ok", "steps": steps, "frames": {"ee": {"error_max_m": 0.01}}})


def write_steps(w: RunLogWriter, steps: int) -> None:
    for k in range(steps):
        t = k * DT
        q = np.sin(t + np.arange(7.0))  # (7,)
        w.joint_state(t, NAMES, q, 0.5 * q, -q)
        pos = np.array([0.1 * t, 0.2, 0.3])
        ref = pos + [0.0, 0.01, 0.0]
        w.frames(
            t,
            {
                "ee": (pos, (1.0, 0.0, 0.0, 0.0), ref, (1.0, 0.0, 0.0, 0.0)),
                "elbow": (pos / 2, (0.0, 1.0, 0.0, 0.0), None, None),
            },
        )
        w.transforms(
            t,
            "world",
            {
                "base": ((0, 0, 0), (1, 0, 0, 0)),
                "link1": (pos, (math.cos(t), 0.0, 0.0, math.sin(t))),
            },
        )
        active = PUSH[0] <= t < PUSH[1]
        f = [0.0, 20.0, 0.0] if active else [0.0, 0.0, 0.0]
        w.wrench(
            t,
            applied=[{"frame": "elbow", "point": [0, 0, 0], "force": f}] if active else [],
            tau_ext_est=q * 0.1,
            f_est=[0.0, 19.0 if active else 0.0, 0.0],
            contact_link="link4" if active else None,
        )
        w.interaction(t, "elbow", active, 20.0 if active else 0.0)
        w.interaction(t, "ee", False, 0.0)
        w.ttc(t, "T3" if active else "T1", [0.0, 0.0, 1.0] if active else [1.0, 0.0, 0.0])
        w.tube(t, "ee", 0.01, 0.02, None if k % 2 else 0.1, 0.2)
        w.message("/custom", t, {"k": k, "ok": True})
