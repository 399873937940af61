"""Small valid files of every format kinteach reads: the seeds the fuzzers mutate."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
T_SAMPLES = 40  # samples of the seed demo: small so a fuzzed learn stays cheap
DT = 0.05  # s


def demo_arrays() -> tuple[np.ndarray, np.ndarray]:
    """(t (T,), X (T, 3)) of a smooth reach, m."""
    t = np.arange(T_SAMPLES) * DT
    s = t / t[-1]
    X = np.stack([0.4 + 0.2 * s, 0.1 * np.sin(np.pi * s), 0.5 - 0.1 * s**2], axis=1)
    return t, X


def demo_csv_text(t: np.ndarray, X: np.ndarray, cols=("x", "y", "z")) -> str:
    lines = ["# seed demo", "t," + ",".join(cols)]
    lines += [",".join(f"{v:.6f}" for v in (ti, *row)) for ti, row in zip(t, X, strict=True)]
    return "\n".join(lines) + "\n"


def write_runlog(path: Path, t: np.ndarray, X: np.ndarray) -> None:
    """A tiny kinteach run log with the ee frame and an interaction window."""
    from kinteach.record import open_run_log

    urdf = "<robot name='tiny'><link name='base'/></robot>"
    meta = {"robot": "lwr4", "frame": "ee", "primitive_sha256": "ab" * 32}
    with open_run_log(path, metadata=meta, urdf_text=urdf) as w:
        for ti, x in zip(t, X, strict=True):
            w.frames(float(ti), {"ee": (x, (1.0, 0.0, 0.0, 0.0), x, (1.0, 0.0, 0.0, 0.0))})
            w.interaction(float(ti), "ee", bool(0.5 <= ti < 1.0), 0.0)
        w.summary({"status": "ok", "steps": int(t.size)})


def build(root: Path) -> dict[str, Path]:
    """Write every seed under ``root``; return name -> path."""
    from kinteach.demo.readers import read_demo
    from kinteach.primitive import save_primitive
    from kinteach.primitive.ops import learn_primitive

    root.mkdir(parents=True, exist_ok=True)
    t, X = demo_arrays()
    out: dict[str, Path] = {}
    out["csv"] = root / "demo.csv"
    out["csv"].write_text(demo_csv_text(t, X))
    out["npz"] = root / "demo.npz"
    np.savez(out["npz"], t=t, data=X, columns=np.array(["x", "y", "z"]))
    out["mcap"] = root / "demo.mcap"
    write_runlog(out["mcap"], t, X)
    prim, _ = learn_primitive([read_demo(out["csv"])], n_states=2, seed=0, name="seed")
    out["primitive"] = root / "prim.json"
    save_primitive(prim, out["primitive"])
    out["teach"] = root / "teach.toml"
    shutil.copy(REPO / "teach" / "a_goal_guide.toml", out["teach"])
    out["teach_force"] = root / "teach_force.toml"
    shutil.copy(REPO / "teach" / "elbow_push.toml", out["teach_force"])
    out["scene"] = root / "scene.toml"
    shutil.copy(REPO / "teach" / "post.scene.toml", out["scene"])
    out["robot_dir"] = root / "lwr4"
    shutil.copytree(REPO / "robots" / "lwr4", out["robot_dir"])
    out["markers"] = root / "markers.csv"
    lines = (REPO / "demos" / "dance" / "markers.csv").read_text().splitlines()
    body = [ln for ln in lines if not ln.startswith("#")]
    out["markers"].write_text("\n".join(body[:6]) + "\n")  # header + 5 samples
    out["mapping"] = root / "mapping.toml"
    shutil.copy(REPO / "kinteach" / "retarget" / "mappings" / "justin19.toml", out["mapping"])
    return out
