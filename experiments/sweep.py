"""Resumable sweeps: run many seeded episodes, append each result to ``runs.jsonl`` as it finishes.

A sweep is a list of :class:`RunSpec`; each is run by a function ``run(spec) -> dict`` (a JSON-able
summary, e.g. :func:`experiments.agents.run_spec`). Results are appended one line per finished run and flushed
at once, so a killed sweep loses only the runs in flight; ``resume=True`` skips every spec whose key is
already in the file, so a resumed sweep duplicates nothing. A line cut short by a kill is dropped on
resume.

Runs go through an executor: in this process (``jobs=1``), local processes (``jobs>1``, started with
``spawn`` so that no thread state of the parent is forked; a script that calls :func:`run_sweep` so needs
the ``if __name__ == "__main__":`` guard; a worker exits when the sweep is killed), or a Dask cluster (``executor="dask"``, the
optional extra ``dask``: a running scheduler's address, or a local cluster of ``jobs`` workers).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

RUNS_FILE = "runs.jsonl"
EXECUTORS = ("local", "dask")


@dataclass(frozen=True)
class RunSpec:
    """One episode of a sweep.

    Attributes:
        world: a named world.
        agent: the agent's name (see ``experiments.agents``).
        seed: the run's seed; the start room and every random choice derive from it.
        max_steps: the step limit.
        options: extra keyword options for the agent, as sorted ``(name, value)`` pairs.
    """

    world: str
    agent: str
    seed: int
    max_steps: int
    options: tuple[tuple[str, object], ...] = field(default=())

    @property
    def key(self) -> str:
        """Identifies the run in ``runs.jsonl``: world, agent, options and seed."""
        opts = ",".join(f"{k}={v}" for k, v in self.options)
        return f"{self.world}|{self.agent}|{opts}|{self.seed}"

    def to_json(self) -> dict:
        d = asdict(self)
        d["options"] = dict(self.options)
        return d


def read_runs(path: Path) -> list[dict]:
    """The finished runs in ``path`` (a ``runs.jsonl``), dropping a last line cut short by a kill.

    Raises:
        ValueError: a line other than the last is not valid JSON (the file is corrupt, not just cut).
    """
    if not path.exists():
        return []
    lines = path.read_text().splitlines()
    runs = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            run = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):
                break
            raise ValueError(f"{path}: line {number} is not valid JSON; the file is corrupt") from None
        if not isinstance(run, dict) or "key" not in run:
            raise ValueError(f"{path}: line {number} is not a run record (no 'key')")
        runs.append(run)
    return runs


def _rewrite(path: Path, runs: list[dict]) -> None:
    tmp = path.with_suffix(".jsonl.tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in runs))
    os.replace(tmp, path)


PARENT_POLL_SECONDS = 1.0
"""How often a local worker checks that the sweep that started it is still alive."""


def _exit_with_parent(parent: int) -> None:
    """In a local worker: exit as soon as the sweep process ``parent`` is gone (killed), instead of idling."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _execute(specs: list[RunSpec], run: Callable[[RunSpec], dict], jobs: int,
             executor: str, scheduler: str | None) -> Iterator[tuple[RunSpec, dict]]:
    if executor == "dask":
        try:
            from dask.distributed import Client, as_completed as dask_as_completed
        except ImportError:
            raise ValueError("executor 'dask' needs the optional extra: pip install 'aifgraph[dask]'") from None
        if scheduler:
            client = Client(scheduler)
        else:
            client = Client(n_workers=jobs, threads_per_worker=1, dashboard_address=None)
        futures = {}
        try:
            futures = {client.submit(run, s, pure=False): s for s in specs}
            for future in dask_as_completed(futures):
                yield futures[future], future.result()
        finally:
            client.cancel(list(futures))
            client.close()
        return
    if jobs <= 1:
        for s in specs:
            yield s, run(s)
        return
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_exit_with_parent, initargs=(os.getpid(),))
    try:
        futures = {pool.submit(run, s): s for s in specs}
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:  # on a failed run or an interrupt, do not start the runs still queued
        pool.shutdown(wait=True, cancel_futures=True)


def run_sweep(
    specs: Iterable[RunSpec],
    run: Callable[[RunSpec], dict],
    out_dir: str | Path,
    *,
    resume: bool = False,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Run every spec not yet in ``out_dir/runs.jsonl`` and return the records of ``specs``.

    A record is ``{"key": spec.key, **spec.to_json(), **run(spec)}``. Records in the file that belong to
    none of ``specs`` (an earlier, larger sweep) are kept in the file and not returned.

    Args:
        specs: the sweep; keys must be unique.
        run: ``run(spec) -> dict``, picklable when ``jobs > 1`` or on Dask.
        out_dir: created if missing.
        resume: skip the specs already in ``runs.jsonl``; without it an existing non-empty file is
            refused, so that two sweeps are never mixed by accident.
        jobs: processes (local) or workers (a local Dask cluster).
        executor: ``"local"`` or ``"dask"``.
        scheduler: address of a running Dask scheduler (``executor="dask"``); None starts a local cluster.
        progress: called as ``progress(done, total)`` after each run.
    """
    specs = list(specs)
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise ValueError("specs must have unique keys (world, agent, options, seed)")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an int >= 1, got {jobs!r}")
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if scheduler is not None and executor != "dask":
        raise ValueError("scheduler is the address of a Dask scheduler: give it with executor='dask'")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / RUNS_FILE
    done = read_runs(path)
    if done and not resume:
        raise ValueError(f"{path} already holds {len(done)} runs; pass resume to continue it or choose another out dir")
    _rewrite(path, done)
    finished = {r["key"] for r in done}
    pending = [s for s in specs if s.key not in finished]
    total = len(specs)
    count = total - len(pending)
    if progress:
        progress(count, total)
    with path.open("a") as f:
        for spec, result in _execute(pending, run, jobs, executor, scheduler):
            record = {"key": spec.key, **spec.to_json(), **result}
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())
            done.append(record)
            count += 1
            if progress:
                progress(count, total)
    wanted = set(keys)
    return [r for r in done if r["key"] in wanted]
