"""Where a sweep's tasks run: a local process pool, or a Dask distributed cluster.

Both take the tasks' payloads as an iterator and yield ``(payload, row)`` as tasks finish,
keeping at most ``window`` tasks submitted and not yet returned (memory bounded however large
the grid). Both run the same function (``kinteach.sweep.worker.execute``) on the same payloads,
so the rows are the same either way (but for their ``timing``).

A lost worker (its process killed, its machine gone) does not end the sweep: its task is
submitted again, up to ``ATTEMPTS`` times in all, and then becomes a row with status ``lost``.
Locally a dead process breaks the whole ``ProcessPoolExecutor``: the pool is rebuilt and every
task it held is submitted again. On Dask the scheduler reschedules the task on another worker
itself (``distributed.scheduler.allowed-failures``) and reports ``KilledWorker`` at the end.

Dask is imported here only, when a scheduler address is given (the ``cluster`` extra).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from kinteach.errors import InputError

ATTEMPTS = 3  # tries of a task whose worker dies: once is bad luck, three times is the task
WINDOW_PER_WORKER = 2  # tasks in flight per worker: one running, one queued behind it

Result = tuple[dict[str, Any], dict[str, Any]]
PRELOAD = [
    "kinteach.sweep.worker",
    "kinteach.sim.loop",
    "kinteach.sim.setup",
    "kinteach.record.writer",
    "kinteach.control.ttc_controller",
    "kinteach.robot",
]


def lost_row(payload: dict[str, Any], cause: str) -> dict[str, Any]:
    """The row of a task whose worker died ``ATTEMPTS`` times."""
    return {"index": payload["index"], "id": payload["id"], "status": "lost", "cause": cause,
            "summary": {}, "refine": {}, "timing": {}}  # fmt: skip


def default_jobs() -> int:
    """The CPU count this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _init_worker() -> None:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the sweep's, which stops the pool


def run_local(
    payloads: Iterable[dict[str, Any]], jobs: int, execute: Callable[[dict], dict] | None = None
) -> Iterator[Result]:
    """Run the payloads on ``jobs`` local processes (see the module docstring); ``execute``
    (default ``kinteach.sweep.worker.execute``) is what runs a payload, a module-level
    function."""
    import concurrent.futures as cf
    import multiprocessing

    if execute is None:
        from kinteach.sweep.worker import execute

    # forkserver: a fresh server process (no fork of this one, which may run threads) imports
    # the run's modules once; each worker forks from it with them loaded (~1 s saved a worker)
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    source = iter(payloads)
    retry: list[dict[str, Any]] = []
    attempts: dict[str, int] = {}
    window = jobs * WINDOW_PER_WORKER
    while True:
        pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker)
        pending: dict[cf.Future, dict[str, Any]] = {}
        broken = False
        try:
            while True:
                while len(pending) < window and not broken:
                    payload = retry.pop(0) if retry else next(source, None)
                    if payload is None:
                        break
                    pending[pool.submit(execute, payload)] = payload
                if not pending:
                    return
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: pending[f]["index"]):
                    payload = pending.pop(fut)
                    try:
                        yield payload, fut.result()
                    except cf.process.BrokenProcessPool:
                        broken = True
                        n = attempts[payload["id"]] = attempts.get(payload["id"], 0) + 1
                        if n >= ATTEMPTS:
                            yield payload, lost_row(payload, f"worker lost {n} times")
                        else:
                            retry.append(payload)
                if broken:
                    for fut, payload in pending.items():  # the rest of a broken pool
                        if fut.done() and fut.exception() is None:
                            yield payload, fut.result()
                        else:
                            retry.append(payload)
                    pending.clear()
                    break
        finally:
            pool.shutdown(wait=not broken, cancel_futures=True)
        retry.sort(key=lambda p: p["index"])


def run_dask(
    payloads: Iterable[dict[str, Any]], address: str, execute: Callable[[dict], dict] | None = None
) -> Iterator[Result]:
    """Run the payloads on the Dask cluster at ``address`` (``tcp://HOST:PORT``); ``execute``
    as for ``run_local`` (importable by the workers)."""
    try:
        # the cluster extra, absent where kinteach is type-checked without it
        from distributed import Client, as_completed  # pyright: ignore[reportMissingImports]
        from distributed.scheduler import KilledWorker  # pyright: ignore[reportMissingImports]
    except ImportError:
        raise InputError(
            "--scheduler needs Dask: pip install 'kinteach[cluster]' (dask[distributed])"
        ) from None
    if execute is None:
        from kinteach.sweep.worker import execute

    try:
        client = Client(address, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise InputError(f"--scheduler {address}: cannot connect: {e}") from None
    try:
        workers = max(
            1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())
        )
        source = iter(payloads)
        futures = {}

        def submit(payload: dict[str, Any]) -> Any:
            # pure=False: the key is ours (the task id), a rerun of a lost task is the scheduler's
            fut = client.submit(execute, payload, key=f"kinteach-run-{payload['id']}", pure=False)
            futures[fut.key] = payload
            return fut

        first = [submit(p) for p in _take(source, workers * WINDOW_PER_WORKER)]
        queue = as_completed(first, loop=client.loop)
        for fut in queue:
            payload = futures.pop(fut.key)
            try:
                row = fut.result()
            except KilledWorker as e:
                row = lost_row(payload, f"worker lost: {str(e).splitlines()[0][:120]}")
            fut.release()
            yield payload, row
            nxt = next(source, None)
            if nxt is not None:
                queue.add(submit(nxt))
    finally:
        client.close()


def _take(it: Iterator[Any], n: int) -> list[Any]:
    out = []
    for _ in range(n):
        x = next(it, None)
        if x is None:
            break
        out.append(x)
    return out
