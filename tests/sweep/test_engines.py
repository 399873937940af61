"""The engines: a lost local worker is retried; a real Dask cluster gives the pool's table."""

from __future__ import annotations

import pytest
from sweep_helpers import always_die, die_once, echo, write_spec

from kinteach.sweep import load_sweep_spec, run_sweep
from kinteach.sweep.engines import ATTEMPTS, WINDOW_PER_WORKER, run_dask, run_local
from kinteach.sweep.results import read_results_csv
from kinteach.sweep.tasks import iter_tasks


def _payloads(tmp_path, n: int) -> list[dict]:
    grid = "f-s = [" + ", ".join(f"{10.0 + i}" for i in range(n)) + "]"
    spec = load_sweep_spec(write_spec(tmp_path, grid))
    return [t.payload(str(tmp_path / "runs")) for t in iter_tasks(spec)]


@pytest.mark.slow
def test_task_of_a_lost_worker_is_run_again(tmp_path) -> None:
    """A worker process dying mid-task breaks the pool; its task runs again on a new pool and
    every task comes back ok."""
    rows = [row for _, row in run_local(_payloads(tmp_path, 3), 1, execute=die_once)]
    assert (tmp_path / "runs" / "died.marker").exists()
    assert sorted(r["index"] for r in rows) == [0, 1, 2]
    assert all(r["status"] == "ok" for r in rows)


def test_task_that_always_kills_its_worker_is_a_lost_row(tmp_path) -> None:
    """A task whose worker dies every time becomes a ``lost`` row after ATTEMPTS tries."""
    rows = [row for _, row in run_local(_payloads(tmp_path, 1), 1, execute=always_die)]
    assert [r["status"] for r in rows] == ["lost"]
    assert f"{ATTEMPTS} times" in rows[0]["cause"]


def test_pool_draws_a_bounded_window_of_tasks() -> None:
    """However many tasks there are, the pool takes at most WINDOW_PER_WORKER per worker from
    the task iterator beyond those it has returned (memory bounded by the window)."""
    drawn = []

    def source():
        for i in range(40):
            drawn.append(i)
            yield {"index": i, "id": f"t{i}", "dir": "/nonexistent"}

    ahead = []
    for k, (_, row) in enumerate(run_local(source(), 2, execute=echo)):
        ahead.append(len(drawn) - k)
        assert row["status"] == "ok"
    assert len(ahead) == 40 and max(ahead) <= 2 * WINDOW_PER_WORKER


@pytest.fixture(scope="module")
def cluster():
    """A Dask LocalCluster of two worker processes (one thread each), started here."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


@pytest.mark.slow
def test_dask_task_of_a_lost_worker_is_run_again(tmp_path, cluster) -> None:
    """A Dask worker process dying mid-task: the scheduler reruns the task elsewhere and every
    task comes back ok."""
    payloads = _payloads(tmp_path, 3)
    rows = [row for _, row in run_dask(payloads, cluster.scheduler_address, execute=die_once)]
    assert (tmp_path / "runs" / "died.marker").exists()
    assert sorted(r["index"] for r in rows) == [0, 1, 2]
    assert all(r["status"] == "ok" for r in rows)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_pools_results(tmp_path, cluster) -> None:
    """The same spec on a Dask LocalCluster (two worker processes, started by the test) and on
    the local pool gives the same results.csv but for its timing columns, the same summary
    figure and byte-identical run logs."""
    spec = load_sweep_spec(
        write_spec(tmp_path, '"teach.force.0.magnitude" = [12.0, 500.0]\nf-s = [10.0, 15.0]')
    )
    local = run_sweep(spec, tmp_path / "local", jobs=2)
    dask = run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert (dask.engine, dask.ran, dask.statuses) == ("dask", 4, local.statuses)
    a = read_results_csv(local.results_csv, timing=False)
    b = read_results_csv(dask.results_csv, timing=False)
    assert a == b and len(a) == 4
    first = a[0]["id"]
    log = f"runs/{first}/run.mcap"
    assert (tmp_path / "local" / log).read_bytes() == (tmp_path / "dask" / log).read_bytes()
    png = [(tmp_path / d / "summary.png").read_bytes() for d in ("local", "dask")]
    assert png[0] == png[1]
