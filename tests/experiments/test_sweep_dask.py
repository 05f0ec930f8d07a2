"""Sweeps on Dask: the records of a serial sweep, runs sent in batches, the local cluster's worker settings.

The local clusters here are real ones (worker processes under nannies, as ``--executor dask`` starts them), of one
or two workers on a few runs of 20 steps: each test takes a few seconds, most of it the workers' start and their
import of the package. The command line's ``--scheduler`` is tested in ``test_cli.py``.
"""

import os
from pathlib import Path

from aifgraph.experiments import sweep
from aifgraph.experiments.agents import run_spec
from aifgraph.experiments.sweep import DASK_BATCH_RUNS, DASK_TASKS_PER_WORKER, RunSpec, run_sweep

TINY = "0 1 2\n"


def tiny_specs(tmp_path, runs: int = 3) -> list[RunSpec]:
    layout = tmp_path / "tiny.txt"
    layout.write_text(TINY)
    return [RunSpec(str(layout), "ours", seed, 20) for seed in range(runs)]


def without_timing(records):
    return sorted(({k: v for k, v in r.items() if k != "cpu_seconds"} for r in records), key=lambda r: r["key"])


def test_a_local_dask_cluster_gives_the_records_of_a_serial_sweep(tmp_path):
    specs = tiny_specs(tmp_path, runs=4)
    serial = run_sweep(specs, run_spec, tmp_path / "serial")
    on_dask = run_sweep(specs, run_spec, tmp_path / "dask", jobs=2, executor="dask")
    assert without_timing(on_dask) == without_timing(serial)


def worker_settings(spec: RunSpec) -> dict:
    """A run that reports the settings of the worker process it runs in."""
    import dask

    return {"malloc_trim_threshold": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            "omp_threads": os.environ.get("OMP_NUM_THREADS"),
            "profiler": dask.config.get("distributed.worker.profile.enabled"), "pid": os.getpid()}


def test_the_worker_settings_of_a_local_cluster_reach_its_workers_and_only_them(tmp_path, monkeypatch):
    # the workers import this module to unpickle worker_settings
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    environ = dict(os.environ)
    records = run_sweep([RunSpec("w", "a", seed, 1) for seed in range(2)], worker_settings, tmp_path, jobs=1,
                        executor="dask")
    assert dict(os.environ) == environ  # the nanny's variables are the workers', not left in this process
    assert [r["malloc_trim_threshold"] for r in records] == [None, None]
    assert [r["profiler"] for r in records] == [False, False]
    assert [r["omp_threads"] for r in records] == ["1", "1"]  # Dask's own limit, kept: one thread per worker
    assert records[0]["pid"] != os.getpid()  # a worker process, not a thread of this one


def test_the_batches_hold_every_run_once_in_order():
    specs = [RunSpec("w", "a", seed, 1) for seed in range(101)]
    batches = sweep._batches(specs, workers=2)
    assert [s for batch in batches for s in batch] == specs


def test_a_long_sweep_goes_in_batches_of_at_most_the_batch_size():
    batches = sweep._batches([RunSpec("w", "a", seed, 1) for seed in range(1000)], workers=2)
    assert max(len(b) for b in batches) == DASK_BATCH_RUNS and len(batches) == -(-1000 // DASK_BATCH_RUNS)


def test_a_short_sweep_gives_each_worker_several_batches():
    workers = 3
    batches = sweep._batches([RunSpec("w", "a", seed, 1) for seed in range(40)], workers=workers)
    assert len(batches) >= workers * DASK_TASKS_PER_WORKER and len(batches[0]) > 1


def test_fewer_runs_than_workers_go_one_a_batch():
    assert [len(b) for b in sweep._batches([RunSpec("w", "a", seed, 1) for seed in range(3)], workers=4)] == [1, 1, 1]
