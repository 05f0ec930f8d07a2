"""One sweep on two local worker processes and on a two-worker local Dask cluster, in the same command: the ratio.

The sweep is a small ``reproduce`` (our agents in both inference modes, the paper's agent and the CSCG baseline in
three worlds), run through :func:`experiments.sweep.run_sweep` into a fresh directory by each executor in turn:

- ``local``: ``jobs=2``, the process pool (the baseline of every ratio);
- ``dask, a task per run, Dask's settings``: how ``--executor dask`` ran before batching
  (``DASK_BATCH_RUNS = 1``, ``DASK_LOCAL_CONFIG`` empty);
- ``dask, batched, Dask's settings``: batches of runs, Dask's worker settings kept;
- ``dask``: as ``--executor dask`` runs now (batches, ``DASK_LOCAL_CONFIG``).

Each is run ``--rounds`` times, the order turned round each round, since the machine is shared, each time in a
process of its own (a Dask nanny writes its workers' variables, ``MALLOC_TRIM_THRESHOLD_`` among them, into the
environment of the process that starts it, where every later worker would inherit them); the wall time includes
starting and stopping the pool or the cluster. Each run also records the minor page faults and the
CPU time of the process that ran it, which show where a worker's time goes. The records of every executor are
checked equal to the local ones (timing and counters aside). Writes ``benchmarks/results/sweep_executors.json``
and ``.md`` with the load average before and after.

    python benchmarks/sweep_executors.py [--runs 2] [--rounds 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_file import RESULTS_DIR, git_commit, write_results  # noqa: E402

from aifgraph.experiments import agents, sweep  # noqa: E402
from aifgraph.experiments.cli import reproduce_specs  # noqa: E402

WORLDS = ("grid_3x3", "grid_4x4", "grid_t_maze")
AGENTS = ("ours", "ours_paper", "cscg")
JOBS = 2
MEASURED = ("cpu_seconds", "minor_faults")
"""The fields of a record that measure the run rather than result from it."""
VARIANTS = {
    "local": ("local", {}),
    "dask, a task per run, Dask's settings": ("dask", {"DASK_BATCH_RUNS": 1, "DASK_LOCAL_CONFIG": {}}),
    "dask, batched, Dask's settings": ("dask", {"DASK_LOCAL_CONFIG": {}}),
    "dask": ("dask", {}),
}
"""Name -> (executor, the module constants of `experiments.sweep` changed for it)."""


def measured_run(spec) -> dict:
    """`experiments.agents.run_spec` with the minor page faults of the process during the run."""
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    result = agents.run_spec(spec)
    return {**result, "minor_faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before}


def run_variant(name: str, specs: list) -> tuple[float, list[dict]]:
    """The wall time of the sweep ``specs`` on variant ``name`` (:data:`VARIANTS`), and its records."""
    executor, constants = VARIANTS[name]
    kept = {key: getattr(sweep, key) for key in constants}
    for key, value in constants.items():
        setattr(sweep, key, value)
    try:
        with tempfile.TemporaryDirectory() as out:
            began = time.perf_counter()
            records = sweep.run_sweep(specs, measured_run, out, jobs=JOBS, executor=executor,
                                      fingerprint=agents.fingerprint, fields=agents.RUN_FIELDS)
            return time.perf_counter() - began, records
    finally:
        for key, value in kept.items():
            setattr(sweep, key, value)


def run_apart(name: str, runs: int) -> tuple[float, list[dict]]:
    """:func:`run_variant` in a fresh process (``--variant``)."""
    child = subprocess.run([sys.executable, __file__, "--variant", name, "--runs", str(runs)], capture_output=True,
                           text=True)
    if child.returncode:
        raise SystemExit(f"{name}: {child.stderr.strip().splitlines()[-1]}")
    answer = json.loads(child.stdout.strip().splitlines()[-1])
    return answer["wall"], answer["records"]


def without_measures(records: list[dict]) -> list[dict]:
    return sorted(({k: v for k, v in r.items() if k not in MEASURED} for r in records), key=lambda r: r["key"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2, help="runs per world and agent (2)")
    parser.add_argument("--rounds", type=int, default=2, help="times each executor runs the sweep (2)")
    parser.add_argument("--variant", choices=VARIANTS, help="run one variant here and print its wall time and records")
    args = parser.parse_args()
    specs = reproduce_specs(WORLDS, AGENTS, agents.INFERENCE, args.runs, args.runs, None)
    if args.variant:
        wall, records = run_variant(args.variant, specs)
        print(json.dumps({"wall": wall, "records": records}))
        return
    load_before = os.getloadavg()
    walls: dict[str, list[float]] = {name: [] for name in VARIANTS}
    cpu: dict[str, list[float]] = {name: [] for name in VARIANTS}
    faults: dict[str, list[int]] = {name: [] for name in VARIANTS}
    reference = None
    for round_ in range(args.rounds):
        for name in (list(VARIANTS) if round_ % 2 == 0 else list(VARIANTS)[::-1]):
            wall, records = run_apart(name, args.runs)
            walls[name].append(wall)
            cpu[name].append(sum(r["cpu_seconds"] for r in records))
            faults[name].append(sum(r["minor_faults"] for r in records))
            if reference is None:
                reference = without_measures(records)
            elif without_measures(records) != reference:
                differing = sorted({f"{r['key']}: {k}" for r, first in zip(without_measures(records), reference)
                                    for k in r if r[k] != first.get(k)})
                raise SystemExit(f"{name}: the records differ from the first executor's: {', '.join(differing)}")
            print(f"round {round_ + 1} {name}: {wall:.1f} s, load {os.getloadavg()[0]:.2f}", flush=True)
    load_after = os.getloadavg()
    local = np.mean(walls["local"])
    rows = {name: {"wall_seconds": [round(w, 2) for w in walls[name]],
                   "wall_over_local": round(float(np.mean(walls[name]) / local), 3),
                   "run_cpu_seconds": round(float(np.mean(cpu[name])), 2),
                   "run_minor_faults": int(np.mean(faults[name]))} for name in VARIANTS}
    command = f"python benchmarks/sweep_executors.py --runs {args.runs} --rounds {args.rounds}"
    figures = {"command": command, "commit": git_commit(), "runs": len(specs), "worlds": list(WORLDS),
               "agents": list(AGENTS), "workers": JOBS, "cpu_count": os.cpu_count(),
               "load_before": [round(v, 2) for v in load_before], "load_after": [round(v, 2) for v in load_after],
               "records_equal": True, "variants": rows}
    path = write_results("sweep_executors", figures)
    lines = [
        "# A sweep on two local processes and on a two-worker local Dask cluster",
        "",
        f"`{command}` at commit {git_commit(short=True)}: {len(specs)} runs ({', '.join(AGENTS)} in "
        f"{', '.join(WORLDS)}), {JOBS} workers, {os.cpu_count()} cores; load average before "
        f"{', '.join(f'{v:.2f}' for v in load_before)}, after {', '.join(f'{v:.2f}' for v in load_after)}. Wall "
        "time of the whole sweep, start and stop of the pool or cluster included; the runs' CPU time and minor "
        "page faults are summed over the runs, measured in the process that ran each. The records of every "
        "executor are equal (timing aside).",
        "",
        "| executor | wall s (each round) | × local | runs' CPU s | runs' minor faults |",
        "|---|---|---|---|---|",
        *[f"| {name} | {', '.join(f'{w:.1f}' for w in walls[name])} | {row['wall_over_local']:.3f} | "
          f"{row['run_cpu_seconds']:.1f} | {row['run_minor_faults']} |" for name, row in rows.items()],
        "",
    ]
    (RESULTS_DIR / "sweep_executors.md").write_text("\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
