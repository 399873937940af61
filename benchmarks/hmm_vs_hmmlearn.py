"""kinteach's HMM learning against hmmlearn 0.3 on realistic point-to-point demos.

    /work/venv/bin/python benchmarks/hmm_vs_hmmlearn.py [--iters 20] [--repeat 5] [--quick]
        [--threads 1]

BLAS runs single-threaded for both libraries by default: OPENBLAS_NUM_THREADS,
OMP_NUM_THREADS and MKL_NUM_THREADS are set to ``--threads`` (default 1) before numpy is
imported (on a loaded 2-core machine BLAS threads fight for the cores and the timings mean
little). Times are CPU times of this process (``time.process_time``; other engineers' jobs on
the shared cores inflate wall time), best of ``--repeat`` interleaved runs; the load average is
printed with them.

1. The same data (5 demos x ~1000 samples, 3-D + time, 7 states, full covariance), the same
   time-ordered start (N equal time segments) and the same number of EM iterations (hmmlearn
   with ``tol=-inf``, so it never stops early; kinteach with ``tol=0``): per-iteration time of
   each and kinteach's speed-up. Final log-likelihoods, both the plain ``log P(O | lambda)`` of
   the final parameters: kinteach's by ``kinteach.hmm.loglikelihood`` (summed over the demos),
   hmmlearn's by its ``score``. hmmlearn runs with its defaults (covars_prior=1e-2,
   min_covar=1e-3) and, for a like-for-like fit, with a prior and floor of 1e-12; kinteach with
   its ridge (``kinteach.hmm.em.RIDGE_REL`` x each dim's variance). kinteach's count includes
   the extra E-step that scores the returned parameters.
2. hmmlearn with its own default start (k-means) on the same data: time, score, or the error.
3. kinteach's full ``learn`` (EM to convergence, Viterbi, temporal statistics) for 5, 10, 20, 50
   demos and 7, 14, 28 states: time, iterations, time per iteration and per sample-state-
   iteration (flat when the cost is linear in samples x states).
Prints tables; not a test.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
import warnings


def _threads_from_argv() -> str:
    if "--threads" in sys.argv:
        return sys.argv[sys.argv.index("--threads") + 1]
    return "1"


THREADS = _threads_from_argv()
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = THREADS  # must happen before numpy is imported

import numpy as np  # noqa: E402

from kinteach.hmm import HMM, learn, loglikelihood  # noqa: E402
from kinteach.hmm.batch import initial_params, pool  # noqa: E402
from kinteach.hmm.em import baum_welch, ridge  # noqa: E402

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


def spatial_model(p, dt: float) -> HMM:
    """An HMM holding EM's spatial parameters (time block: 0 s mean, 1 s^2, uncorrelated), for
    ``kinteach.hmm.loglikelihood``, which reads only the spatial part."""
    N, M, D = p.mu.shape
    means = np.concatenate([np.zeros((N, M, 1)), p.mu], axis=2)
    cov = np.zeros((N, M, 1 + D, 1 + D))
    cov[..., 0, 0] = 1.0
    cov[..., 1:, 1:] = p.Sigma
    return HMM(p.pi, p.A, p.c, means, cov, dt)


def plain_loglik(data, p) -> float:
    """``sum_e log P(O^e | lambda)`` of the spatial parameters, by kinteach.hmm.loglikelihood."""
    model = spatial_model(p, data.dt)
    b = np.cumsum(np.concatenate(([0], data.lengths)))
    return sum(loglikelihood(model, data.X[b[e] : b[e + 1]]) for e in range(len(data.lengths)))


def same_start(iters: int, repeat: int) -> None:
    data = pool(make_demos(5))
    N = 7
    r = ridge(data.X, np.repeat(data.seq_w, data.lengths))
    start, _ = initial_params(data, N, 1, r)
    runs = {"kinteach": [], "hmmlearn (prior 1e-12)": [], "hmmlearn (defaults)": []}
    finals = {}
    for _ in range(repeat):
        t0 = time.process_time()
        p, log = baum_welch(data.X, data.lengths, data.seq_w, start, r, max_iter=iters, tol=0.0)
        runs["kinteach"].append((time.process_time() - t0) / iters)
        finals["kinteach"] = plain_loglik(data, p)
        for name, prior in (("hmmlearn (prior 1e-12)", 1e-12), ("hmmlearn (defaults)", None)):
            h = hmmlearn_model(N, start, prior)
            h.n_iter = iters
            t0 = time.process_time()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                h.fit(data.X, data.lengths)
            runs[name].append((time.process_time() - t0) / iters)
            finals[name] = float(h.score(data.X, data.lengths))
    L = int(data.lengths.sum())
    print(
        f"\n1. same data ({len(data.lengths)} demos, {L} samples, D=3, N={N}, full cov), "
        f"same time-ordered start, {iters} EM iterations, best of {repeat} (CPU time)"
    )
    print(f"{'':26s}{'ms/iteration':>14s}{'final log-lik':>16s}{'time / kinteach':>17s}")
    base = min(runs["kinteach"])
    for name, ts in runs.items():
        print(f"{name:26s}{1e3 * min(ts):14.2f}{finals[name]:16.2f}{min(ts) / base:17.2f}")
    ref = min(runs["hmmlearn (prior 1e-12)"])
    print(
        f"kinteach per-iteration time / hmmlearn's (prior 1e-12): {base / ref:.3f} "
        f"(kinteach {ref / base:.2f}x faster); final log-lik kinteach - hmmlearn: "
        f"{finals['kinteach'] - finals['hmmlearn (prior 1e-12)']:+.2f}"
    )


def hmmlearn_default_start(iters: int) -> None:
    from hmmlearn.hmm import GaussianHMM

    print(f"\n2. hmmlearn with its default start (k-means), {iters} iterations, 5 data sets")
    print(f"{'seed':>6s}{'s':>8s}{'log-lik':>14s}  states in time order / error")
    for seed in range(5):
        data = pool(make_demos(5, seed=seed))
        h = GaussianHMM(7, covariance_type="full", n_iter=iters, random_state=seed)
        t0 = time.process_time()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                h.fit(data.X, data.lengths)
                ll = h.score(data.X, data.lengths)
            ordered = bool(np.all(np.diff(h.decode(data.X[: data.lengths[0]])[1]) >= 0))
            msg = f"{ll:14.2f}  {'yes' if ordered else 'NO'}"
        except Exception as exc:  # hmmlearn fails on some starts; report, do not hide
            msg = f"{'-':>14s}  {type(exc).__name__}: {str(exc)[:50]}"
        print(f"{seed:6d}{time.process_time() - t0:8.2f}{msg}")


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
            t0 = time.process_time()
            _, rep = learn(seqs, N)
            dt = time.process_time() - t0
            it = max(rep.iterations, 1)
            print(
                f"{E:6d}{N:4d}{L:9d}{dt:8.2f}{rep.iterations:7d}{1e3 * dt / it:9.2f}"
                f"{1e9 * dt / it / (L * N):24.1f}{str(rep.converged):>11s}"
                f"{str(rep.fell):>6s}"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip the large scaling cases")
    ap.add_argument("--threads", type=int, default=1, help="BLAS threads (set before numpy)")
    args = ap.parse_args()
    logging.getLogger("hmmlearn").setLevel(logging.ERROR)  # its "not converging" lines
    print(
        f"BLAS threads: OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, "
        f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']} (set before numpy was imported, "
        "for both libraries)"
    )
    print("load average at start (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    same_start(args.iters, args.repeat)
    hmmlearn_default_start(args.iters)
    scaling(args.quick)
    print("load average at end (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
