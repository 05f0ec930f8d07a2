"""Resumable sweeps: run many seeded episodes, append each result to ``runs.jsonl`` as it finishes.

A sweep is a list of :class:`RunSpec`; each is run by a function ``run(spec) -> dict`` (a JSON-able
summary, e.g. :func:`experiments.agents.run_spec`). Results are appended one line per finished run and flushed
at once, so a killed sweep loses only the runs in flight. Each record carries a fingerprint of everything that
determines its run (``fingerprint(spec)``, e.g. :func:`experiments.agents.fingerprint`); ``resume=True``
skips every spec whose record is in the file with that fingerprint and runs the others, so a resumed sweep
duplicates nothing and reuses no run made with other settings. A line cut short by a kill, a line that is
not a record, a record without the fields asked for, a record of another fingerprint and a second record of
one run are dropped on resume, each kind reported in one line. The sweep holds its directory
(`experiments.files.DirectoryLock`) while it runs, first removes the temporary files of writers killed in it
(`experiments.files.remove_stray_temporaries`), and rewrites ``runs.jsonl`` only by replacing it whole.

Runs go through an executor: in this process (``jobs=1``), local processes (``jobs>1``, started with
``spawn`` so that no thread state of the parent is forked; a script that calls :func:`run_sweep` so needs
the ``if __name__ == "__main__":`` guard; a worker exits when the sweep is killed), or a Dask cluster (``executor="dask"``, the
optional extra ``dask``: a running scheduler's address, or a local cluster of ``jobs`` workers). On Dask the runs
go in batches, a task each (:data:`DASK_BATCH_RUNS`), so a killed sweep loses the batches in flight; the local
cluster's workers run without the settings of Dask's that slowed our runs (:data:`DASK_LOCAL_CONFIG`).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import threading
import time
import warnings
from collections.abc import Callable, Collection, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from aifgraph.experiments.files import DirectoryLock, naming, remove_stray_temporaries, write_text

RUNS_FILE = "runs.jsonl"
EXECUTORS = ("local", "dask")
SCHEDULER_TIMEOUT_SECONDS = 10
"""How long a sweep tries to reach a running Dask scheduler (``scheduler=``) before it gives up."""


class SchedulerUnreachable(Exception):
    """The Dask scheduler at the address given could not be reached (the message names it)."""


def check_scheduler(address: str) -> str:
    """``address`` resolved as Dask resolves a scheduler's (``tcp://`` when it names no protocol; needs the
    optional extra ``dask``).

    Raises:
        ValueError: ``address`` is not an address (the message names it).
        SchedulerUnreachable: its host name does not resolve.
    """
    from distributed.comm import resolve_address

    try:
        return resolve_address(address)
    except ValueError as error:
        raise ValueError(f"{address!r} is not the address of a Dask scheduler (like tcp://HOST:PORT): "
                         f"{error}") from None
    except OSError as error:
        raise SchedulerUnreachable(f"the Dask scheduler at {address} could not be reached: "
                                   f"{error.strerror or error}") from None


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


def _read_lines(path: Path, warn: Callable[[str], None]) -> list[tuple[int, dict]]:
    """``(line number, record)`` of every sound record line of ``path``; the others are reported to ``warn``."""
    if not path.exists():
        return []
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    records, unreadable = [], []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            record = None
        if isinstance(record, dict) and isinstance(record.get("key"), str):
            records.append((number, record))
        else:
            unreadable.append(number)
    if unreadable:
        warn(f"{path}: {_lines(unreadable)} not a run record (cut short by a kill, or not JSON, or no 'key'); "
             "dropped, the runs are done again")
    return records


def _lines(numbers: list[int]) -> str:
    shown = ", ".join(str(n) for n in numbers[:5]) + (f" and {len(numbers) - 5} more" if len(numbers) > 5 else "")
    return f"line{'s' * (len(numbers) > 1)} {shown} {'are' if len(numbers) > 1 else 'is'}"


def read_runs(path: Path, warn: Callable[[str], None] = warnings.warn) -> list[dict]:
    """The run records in ``path`` (a ``runs.jsonl``), in file order; a line that is not a record (cut short
    by a kill, not JSON, no ``key``) is reported to ``warn`` and left out."""
    return [record for _, record in _read_lines(Path(path), warn)]


def spec_fingerprint(spec: RunSpec) -> str:
    """The default fingerprint of a run: a hash of its spec (so a changed step limit or option is a new run)."""
    return fingerprint_of(spec.to_json())


def fingerprint_of(value) -> str:
    """A short hash of a JSON-able ``value`` (keys sorted)."""
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:16]


def _usable(lines: list[tuple[int, dict]], wanted: dict[str, str], fields: Collection[str], path: Path,
            warn: Callable[[str], None]) -> list[dict]:
    """The records to keep: each key once (the first sound line), those of ``wanted`` (key -> fingerprint)
    only when they carry that fingerprint and every field of ``fields``; the others are reported."""
    kept, seen = [], {}
    problems: dict[str, list[int]] = {}
    for number, record in lines:
        key = record["key"]
        if key in wanted:
            missing = [name for name in fields if name not in record]
            if missing:
                problems.setdefault(f"without the fields {', '.join(missing)}", []).append(number)
                continue
            if "fingerprint" not in record:
                problems.setdefault("recorded without a fingerprint (by an older version)", []).append(number)
                continue
            if record["fingerprint"] != wanted[key]:
                problems.setdefault("recorded with another configuration (its fingerprint differs: step limit, "
                                    "agent configuration, world content, noise, package version or source code changed)",
                                    []).append(number)
                continue
        if key in seen:
            problems.setdefault(f"a repeat of an earlier record (first: line {seen[key]})", []).append(number)
            continue
        seen[key] = number
        kept.append(record)
    for problem, numbers in problems.items():
        then = "the first is kept" if problem.startswith("a repeat") else "the runs are done again"
        warn(f"{path}: {_lines(numbers)} {problem}; dropped, {then}")
    return kept


def _rewrite(path: Path, runs: list[dict]) -> None:
    write_text(path, "".join(json.dumps(r) + "\n" for r in runs))


PARENT_POLL_SECONDS = 1.0
"""How often a local worker checks that the sweep that started it is still alive."""


def _exit_with_parent(parent: int) -> None:
    """In a local worker: exit as soon as the sweep process ``parent`` is gone (killed), instead of idling."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


DASK_BATCH_RUNS = 8
"""The most runs one Dask task holds. A task costs the scheduler a few milliseconds (measured: 200 empty tasks
on a two-worker local cluster took 0.85 s, in a process pool 0.05 s), as much as a short run of our agents, so
runs go to Dask in batches; a batch's records are written when the batch ends, so a killed sweep loses the
batches in flight."""
DASK_TASKS_PER_WORKER = 4
"""Batches are made small enough that each worker gets at least this many, so that no worker idles at the end
behind another's long batch."""
DASK_LOCAL_CONFIG = {
    # The nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its workers; that turns off glibc's adaptive mmap threshold,
    # so every large array is a fresh mapping: a CSCG run in grid_4x4 measured 4 times the minor page faults
    # under it, and a third more CPU time (system time 0.3 s -> 1.3 s).
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    # The statistical profiler samples every worker thread every 10 ms; nothing here reads its profiles.
    "distributed.worker.profile.enabled": False,
}
"""The Dask settings of the local cluster a sweep starts (``executor="dask"`` without ``scheduler``); a running
scheduler's workers keep their own."""


def _batches(specs: list[RunSpec], workers: int) -> list[list[RunSpec]]:
    """``specs`` cut, in order, into batches of at most :data:`DASK_BATCH_RUNS` runs and at least
    :data:`DASK_TASKS_PER_WORKER` batches per worker (while there are runs enough)."""
    size = max(1, min(DASK_BATCH_RUNS, len(specs) // (workers * DASK_TASKS_PER_WORKER)))
    return [specs[i:i + size] for i in range(0, len(specs), size)]


def _run_batch(run: Callable[[RunSpec], dict], batch: list[RunSpec]) -> list[dict]:
    """A Dask task: the results of a batch's runs, in its order."""
    return [run(spec) for spec in batch]


def _on_dask(specs: list[RunSpec], run: Callable[[RunSpec], dict], jobs: int,
             scheduler: str | None) -> Iterator[tuple[RunSpec, dict]]:
    """Runs in batches (:func:`_batches`) on the scheduler at ``scheduler``, or on a local cluster of ``jobs``
    single-threaded worker processes (:data:`DASK_LOCAL_CONFIG`)."""
    try:
        import dask
        from dask.distributed import Client, as_completed as dask_as_completed
    except ImportError:
        raise ValueError("executor 'dask' needs the optional extra: pip install 'aifgraph[dask]'") from None
    if scheduler:
        try:
            client = Client(check_scheduler(scheduler), timeout=SCHEDULER_TIMEOUT_SECONDS)
        except OSError as error:
            raise SchedulerUnreachable(f"the Dask scheduler at {scheduler} could not be reached: {error}") from None
    else:
        environ = dict(os.environ)
        try:  # a client given no address starts a cluster, and stops it on close
            with dask.config.set(DASK_LOCAL_CONFIG):
                client = Client(n_workers=jobs, threads_per_worker=1, dashboard_address=None)
        finally:  # each nanny sets its workers' variables in this process's environment too, for good
            os.environ.clear()
            os.environ.update(environ)
    futures = {}
    try:
        workers = sum(client.nthreads().values()) or 1
        futures = {client.submit(_run_batch, run, batch, pure=False): batch
                   for batch in _batches(specs, workers)}
        for future in dask_as_completed(futures):
            yield from zip(futures[future], future.result())
    finally:
        client.cancel(list(futures))
        client.close()


def _execute(specs: list[RunSpec], run: Callable[[RunSpec], dict], jobs: int,
             executor: str, scheduler: str | None) -> Iterator[tuple[RunSpec, dict]]:
    if executor == "dask":
        yield from _on_dask(specs, run, jobs, scheduler)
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
    fingerprint: Callable[[RunSpec], str] = spec_fingerprint,
    fields: Collection[str] = (),
    warn: Callable[[str], None] = warnings.warn,
) -> list[dict]:
    """Run every spec not yet in ``out_dir/runs.jsonl`` and return the records of ``specs``.

    A record is ``{"key": spec.key, **run(spec), **spec.to_json(), "fingerprint": fingerprint(spec)}`` (the
    spec's fields win over the result's). Records in the file that belong to none of ``specs`` (an earlier,
    larger sweep) are kept in the file and not returned. While it runs, the sweep holds ``out_dir``
    (`experiments.files.DirectoryLock`): a second sweep of the same directory is refused at once.

    On resume, a record of one of ``specs`` is used only if it carries the spec's fingerprint and every name
    of ``fields``; else it is dropped and its run done again. A line that is not a record, and the second
    record of one key, are dropped too. Each of these is reported to ``warn`` (one message per kind).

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
        fingerprint: ``fingerprint(spec) -> str``, a hash of everything that determines the run's result.
        fields: the names every usable record holds (besides the spec's).
        warn: called with a one-line message for each kind of record dropped on resume.

    Raises:
        ValueError: duplicate keys, a bad ``jobs``, ``executor`` or ``scheduler``, or runs in the file without
            ``resume``.
        SchedulerUnreachable: no Dask scheduler answered at ``scheduler`` within
            :data:`SCHEDULER_TIMEOUT_SECONDS`.
        experiments.files.Locked: another process holds ``out_dir``.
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
    path = out / RUNS_FILE
    wanted = {s.key: fingerprint(s) for s in specs}
    required = ("key", *RunSpec.__dataclass_fields__, *fields)
    with DirectoryLock(out):
        remove_stray_temporaries(out)
        if not resume and path.exists() and path.read_bytes().strip():
            raise ValueError(f"{path} already holds runs; pass resume to continue it or choose another out dir")
        done = _usable(_read_lines(path, warn), wanted, required, path, warn)
        _rewrite(path, done)
        finished = {r["key"] for r in done}
        pending = [s for s in specs if s.key not in finished]
        total = len(specs)
        count = total - len(pending)
        if progress:
            progress(count, total)
        with path.open("a") as f:
            for spec, result in _execute(pending, run, jobs, executor, scheduler):
                record = {"key": spec.key, **result, **spec.to_json(), "fingerprint": wanted[spec.key]}
                with naming(path):
                    f.write(json.dumps(record) + "\n")
                    f.flush()
                    os.fsync(f.fileno())
                done.append(record)
                count += 1
                if progress:
                    progress(count, total)
    return [r for r in done if r["key"] in wanted]
