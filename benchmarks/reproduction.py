"""How well a learned primitive reproduces its demonstrations, raw time against aligned time.

For ``demos/pick`` (demo_00..04) and a synthetic set of one S-shaped motion with durations spread
+-20 % and a warped speed, at 5, 7, 10, 14 and 20 states, prints per row:

- ``rms_mm``: RMS distance of the generated mean from the demonstrations' aligned mean (both
  read on a phase 0..1, so a primitive's own duration does not count);
- ``v_peak`` / ``a_peak``: the generated mean's peak speed / acceleration over the demos' (the
  mean of their per-demo peaks, on their own clocks);
- ``tube``: the tube's mean width (3 sqrt var) over the demos' aligned spread (3 std);
- ``T_s``: the generated duration against the demos' median duration;

for kinteach on raw seconds with eq. 1 (the papers' form), raw with the smooth blend, aligned
with eq. 1, aligned with the smooth blend (the default), the duration method as printed and
smooth on aligned time, beside gmr's GMR (``gmr.GMM.from_samples`` with the same number of
components, on the same aligned data). Then the wall time of ``kinteach learn`` of 5 x 1000
samples as a whole process.

Run: ``python benchmarks/reproduction.py`` (needs the benchmark extra: ``pip install '.[bench]'``).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from kinteach.demo.readers import read_demos  # noqa: E402
from kinteach.demo.warped import warped_s_demos  # noqa: E402
from kinteach.hmm import generate, learn  # noqa: E402
from kinteach.hmm.align import align_demos  # noqa: E402
from kinteach.primitive.ops import ALIGNED_TOL  # noqa: E402

STATES = (5, 7, 10, 14, 20)
PHASE = np.linspace(0.0, 1.0, 501)


def pick_demos():
    demos = read_demos([str(p) for p in sorted((ROOT / "demos/pick").glob("demo_0[0-4].csv"))])
    return [(d.t - d.t[0], d.data) for d in demos]


def synthetic_demos(count: int = 5, seed: int = 0, dt: float = 0.01):
    """One S-shaped motion; durations 8 s +-20 %, speed warped, 1 mm noise
    (``kinteach.demo.warped``)."""
    return warped_s_demos(count, seed=seed, dt=dt)


def on_phase(t: np.ndarray, X: np.ndarray) -> np.ndarray:
    u = (t - t[0]) / (t[-1] - t[0])
    return np.column_stack([np.interp(PHASE, u, x) for x in X.T])


def peaks(t: np.ndarray, X: np.ndarray, smooth: int = 5) -> tuple[float, float]:
    """Peak speed and acceleration (a 5-sample moving average before differencing, against
    sensor noise)."""
    k = np.ones(smooth) / smooth
    Xs = np.column_stack([np.convolve(x, k, mode="valid") for x in X.T])
    ts = t[smooth // 2 : smooth // 2 + len(Xs)]
    V = np.gradient(Xs, ts, axis=0)
    A = np.gradient(V, ts, axis=0)
    return float(np.linalg.norm(V, axis=1).max()), float(np.linalg.norm(A, axis=1).max())


def gmr_mean(aligned, N: int):
    from gmr import GMM

    data = np.vstack([np.column_stack([u, X]) for u, X in aligned.sequences])
    gmm = GMM(n_components=N, random_state=np.random.RandomState(0))
    gmm.from_samples(data)
    u = aligned.sequences[0][0]
    mean = gmm.predict(np.array([0]), u[:, None])
    var = np.empty_like(mean)
    for k, uk in enumerate(u):
        var[k] = np.diag(gmm.condition(np.array([0]), np.array([uk])).covariances[0])
    return u, mean, var


def row(name, t, mean, var, ref, spread, v_demo, a_demo, T_demo):
    rms = float(np.sqrt(np.mean(np.sum((on_phase(t, mean) - ref) ** 2, axis=1)))) * 1e3
    v, a = peaks(t, mean)
    tube = float(np.mean(3.0 * np.sqrt(np.maximum(var, 0.0)))) / spread
    return dict(
        name=name, rms_mm=rms, v_peak=v / v_demo, a_peak=a / a_demo, tube=tube, T=t[-1] / T_demo
    )


def bench(label, seqs):
    aligned = align_demos(seqs, "aligned")
    ref = np.mean([on_phase(u, X) for u, X in aligned.sequences], axis=0)  # (P, D)
    spread = float(np.mean(3.0 * np.std([X for _, X in aligned.sequences], axis=0)))
    pk = np.array([peaks(t, X) for t, X in seqs])
    v_demo, a_demo = pk.mean(axis=0)
    T_demo = float(np.median([t[-1] for t, _ in seqs]))
    print(f"\n{label}: {len(seqs)} demos, durations {[round(float(t[-1]), 2) for t, _ in seqs]} s")
    print(
        f"{'N':>3} {'variant':<22} {'rms_mm':>7} {'v_peak':>7} {'a_peak':>7} {'tube':>6} {'T':>5}"
    )
    for N in STATES:
        rows = []
        for mode in ("raw", "aligned"):
            data = seqs if mode == "raw" else aligned.sequences
            model, _ = learn(
                data, N, **({"joint_time": True, "tol": ALIGNED_TOL} if mode == "aligned" else {})
            )
            for blend in ("eq1", "smooth"):
                g = generate(model, blend=blend)
                rows.append(
                    row(f"{mode}/{blend}", g.t, g.mean, g.var, ref, spread, v_demo, a_demo, T_demo)
                )
            # seed 000's duration method: its per-state phase aligns the demos through the
            # HMM's segmentation (on raw time), beside DTW's alignment
            for blend in ("eq1", "smooth"):
                g = generate(model, method="duration", blend=blend)
                name = f"{mode}/duration/{blend}"
                rows.append(row(name, g.t, g.mean, g.var, ref, spread, v_demo, a_demo, T_demo))
        u, mean, var = gmr_mean(aligned, N)
        rows.append(row("gmr (aligned)", u, mean, var, ref, spread, v_demo, a_demo, T_demo))
        for r in rows:
            print(
                f"{N:>3} {r['name']:<22} {r['rms_mm']:7.2f} {r['v_peak']:7.2f} "
                f"{r['a_peak']:7.2f} {r['tube']:6.2f} {r['T']:5.2f}"
            )


def learn_wall_time() -> float:
    with tempfile.TemporaryDirectory() as d:
        files = []
        for k, (t, X) in enumerate(synthetic_demos(5, seed=1, dt=0.008)):
            n = 1000
            t, X = t[:n], X[:n]
            p = Path(d) / f"d{k}.csv"
            np.savetxt(p, np.column_stack([t, X]), delimiter=",", header="t,x,y,z", comments="")
            files.append(str(p))
        cmd = [sys.executable, "-m", "kinteach", "learn", *files, "-o", f"{d}/p.json"]
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
            best = min(best, time.perf_counter() - t0)
            Path(f"{d}/p.json").unlink()
        return best


def main() -> None:
    bench("demos/pick", pick_demos())
    bench("synthetic S, durations +-20 %, warped speed", synthetic_demos())
    print(
        f"\nkinteach learn, 5 x 1000 samples, whole process: {learn_wall_time():.2f} s (best of 3)"
    )


if __name__ == "__main__":
    main()
