"""kinteach's HMM learning against hmmlearn 0.3 on realistic point-to-point demos.

    /work/venv/bin/python benchmarks/hmm_vs_hmmlearn.py [--iters 20] [--repeat 3] [--quick]
        [--threads N]

``--threads N`` sets OPENBLAS_NUM_THREADS / OMP_NUM_THREADS before numpy loads. hmmlearn's time
depends strongly on it on a loaded machine (BLAS threads fighting for cores); kinteach's
recursions are single-threaded numpy either way. Use ``--threads 1`` for a like-for-like
single-core comparison.

1. The same data (5 demos x ~1000 samples, 3-D + time, 7 states, full covariance), the same
   time-ordered start (N equal time segments) and the same number of EM iterations: per-iteration
   time of kinteach and hmmlearn (best of --repeat runs, interleaved), and both final
   log-likelihoods, each scored by hmmlearn's ``score`` (plain HMM likelihood, no end
   constraint) on the final spatial parameters. hmmlearn runs with its defaults
   (covars_prior=1e-2, min_covar=1e-3) and, for a like-for-like fit, with a prior and floor of
   1e-12; kinteach with its ridge (1e-4 x each dim's variance).
2. hmmlearn with its own default start (k-means) on the same data: time, score, or the error.
3. kinteach's full ``learn`` (EM to convergence, Viterbi, temporal statistics) for 5, 10, 20, 50
   demos and 7, 14, 28 states: time, iterations, time per iteration and per sample-state.
Prints tables; not a test.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

if "--threads" in sys.argv:  # must happen before numpy is imported
    _n = sys.argv[sys.argv.index("--threads") + 1]
    os.environ["OPENBLAS_NUM_THREADS"] = os.environ["OMP_NUM_THREADS"] = _n

import numpy as np  # noqa: E402

from kinteach.hmm import learn  # noqa: E402
from kinteach.hmm.em import baum_welch, ridge  # noqa: E402
from kinteach.hmm.learn import initial_params, pool  # noqa: E402

DT = 0.005  # s, 200 Hz


def make_demos(n_demos: int, samples: int = 1000, seed: int = 0):
    """Minimum-jerk reaches [m] between a fixed start and a varied goal, with a via-point bump,
    +-10 % speed, a slow 2 mm wobble and 0.3 mm sensor noise."""
    rng = np.random.default_rng(seed)
    start = np.array([0.45, -0.25, 0.35])
    goal = np.array([0.55, 0.25, 0.12])
    out = []
    for _ in range(n_demos):
        T = int(samples * rng.uniform(0.9, 1.1))
        s = np.linspace(0.0, 1.0, T)[:, None]
        g = goal + 0.01 * rng.standard_normal(3)
        via = np.array([0.0, 0.0, 0.08]) * rng.normal(1.0, 0.15) * np.sin(np.pi * s)
        wobble = 0.002 * np.sin(2 * np.pi * (s * rng.uniform(1, 3) + rng.uniform()))
        X = start + (10 * s**3 - 15 * s**4 + 6 * s**5) * (g - start) + via + wobble
        X += 3e-4 * rng.standard_normal((T, 3))
        out.append((np.arange(T) * DT, X))
    return out


def hmmlearn_model(n, start, prior: float | None):
    from hmmlearn.hmm import GaussianHMM

    kw = {} if prior is None else {"covars_prior": prior, "min_covar": prior}
    h = GaussianHMM(n, covariance_type="full", init_params="", params="stmc", tol=-np.inf, **kw)
    h.startprob_, h.transmat_ = start.pi, start.A
    h.means_, h.covars_ = start.mu[:, 0], start.Sigma[:, 0]
    return h


def score(X, lengths, p) -> float:
    from hmmlearn.hmm import GaussianHMM

    h = GaussianHMM(len(p.pi), covariance_type="full", init_params="", params="")
    h.startprob_, h.transmat_, h.means_, h.covars_ = p.pi, p.A, p.mu[:, 0], p.Sigma[:, 0]
    return float(h.score(X, lengths))


def same_start(iters: int, repeat: int) -> None:
    data = pool(make_demos(5))
    N = 7
    r = ridge(data.X, np.repeat(data.seq_w, data.lengths))
    start, _ = initial_params(data, N, 1, r)
    runs = {"kinteach": [], "hmmlearn (defaults)": [], "hmmlearn (prior 1e-12)": []}
    finals = {}
    for _ in range(repeat):
        t0 = time.perf_counter()
        p, log = baum_welch(data.X, data.lengths, data.seq_w, start, r, max_iter=iters, tol=0.0)
        runs["kinteach"].append((time.perf_counter() - t0) / iters)
        finals["kinteach"] = score(data.X, data.lengths, p)
        for name, prior in (("hmmlearn (defaults)", None), ("hmmlearn (prior 1e-12)", 1e-12)):
            h = hmmlearn_model(N, start, prior)
            h.n_iter = iters
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                h.fit(data.X, data.lengths)
            runs[name].append((time.perf_counter() - t0) / iters)
            finals[name] = float(h.score(data.X, data.lengths))
    L = int(data.lengths.sum())
    print(
        f"\n1. same data ({len(data.lengths)} demos, {L} samples, D=3, N={N}, full cov), "
        f"same time-ordered start, {iters} EM iterations, best of {repeat}"
    )
    print(f"{'':26s}{'ms/iteration':>14s}{'final log-lik':>16s}{'speed-up':>10s}")
    base = min(runs["kinteach"])
    for name, ts in runs.items():
        print(f"{name:26s}{1e3 * min(ts):14.2f}{finals[name]:16.2f}{min(ts) / base:10.2f}")


def hmmlearn_default_start(iters: int) -> None:
    from hmmlearn.hmm import GaussianHMM

    print(f"\n2. hmmlearn with its default start (k-means), {iters} iterations, 5 data sets")
    print(f"{'seed':>6s}{'s':>8s}{'log-lik':>14s}  states in time order / error")
    for seed in range(5):
        data = pool(make_demos(5, seed=seed))
        h = GaussianHMM(7, covariance_type="full", n_iter=iters, random_state=seed)
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                h.fit(data.X, data.lengths)
                ll = h.score(data.X, data.lengths)
            ordered = bool(np.all(np.diff(h.decode(data.X[: data.lengths[0]])[1]) >= 0))
            msg = f"{ll:14.2f}  {'yes' if ordered else 'NO'}"
        except Exception as exc:  # hmmlearn fails on some starts; report, do not hide
            msg = f"{'-':>14s}  {type(exc).__name__}: {str(exc)[:50]}"
        print(f"{seed:6d}{time.perf_counter() - t0:8.2f}{msg}")


def scaling(quick: bool) -> None:
    print("\n3. kinteach learn (EM to tol 1e-6, Viterbi, temporal stats), ~1000 samples/demo")
    print(
        f"{'demos':>6s}{'N':>4s}{'samples':>9s}{'s':>8s}{'iters':>7s}{'ms/iter':>9s}"
        f"{'ns/(sample*state*iter)':>24s}{'converged':>11s}{'fell':>6s}"
    )
    for E in (5, 10, 20, 50):
        for N in (7, 14, 28):
            if quick and E * N > 140:
                continue
            seqs = make_demos(E, seed=E)
            L = sum(len(t) for t, _ in seqs)
            t0 = time.perf_counter()
            _, rep = learn(seqs, N)
            dt = time.perf_counter() - t0
            it = max(rep.iterations, 1)
            print(
                f"{E:6d}{N:4d}{L:9d}{dt:8.2f}{rep.iterations:7d}{1e3 * dt / it:9.2f}"
                f"{1e9 * dt / it / (L * N):24.1f}{str(rep.converged):>11s}"
                f"{str(rep.fell):>6s}"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="skip the large scaling cases")
    ap.add_argument("--threads", type=int, default=None, help="BLAS threads (set before numpy)")
    args = ap.parse_args()
    print(f"BLAS threads: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'default')}")
    same_start(args.iters, args.repeat)
    hmmlearn_default_start(args.iters)
    scaling(args.quick)


if __name__ == "__main__":
    main()
