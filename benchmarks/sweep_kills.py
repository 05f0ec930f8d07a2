"""Concurrent resumes and ``kill -9`` at random points of 100 seeded trials lose and duplicate nothing: the counts.

A trial: ``KILLS`` rounds, each starting two sweep processes of ``RUNS`` fake runs on one directory at once
(``tests/experiments/sweep_child.py``: one holds the directory, the other is refused or runs after it), waiting
until both are imported and SIGKILL-ing both a seeded ``uniform(0, LONGEST_DELAY)`` seconds later; then the sweep
is finished in this process. Every 4th trial runs its sweeps with ``jobs=2``.

Counted, after every kill: the records on disk, the lines cut short (only the last line may be), lines not
whole in the middle of the file, records repeated, records whose result is wrong; how each child ended
(killed, finished, refused by the lock). At the end of a trial: the runs done again by the finishing sweep
(they must be exactly those missing), the runs lost or duplicated in the final file, and any warning other
than "not a run record" (the cut line). :func:`trial` is also what ``tests/experiments/test_sweep_kills.py``
(slow) asserts on.

    python benchmarks/sweep_kills.py            # 100 trials, a few minutes on 2 cores

Results: ``benchmarks/results/sweep_kills.json`` (totals, the spread of the records on disk at the kills, the
load, the CPU time).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CHILD = HERE.parent / "tests" / "experiments" / "sweep_child.py"
sys.path.insert(0, str(CHILD.parent))
sys.path.insert(0, str(HERE))
import sweep_child  # noqa: E402
from results_file import write_results  # noqa: E402

from aifgraph.experiments.sweep import RUNS_FILE, read_runs, run_sweep, spec_fingerprint  # noqa: E402

TRIALS = 100
RUNS = 30
KILLS = 3
LONGEST_DELAY = 0.15
"""Seconds after the sweeps are ready: a kill lands in the locking, the rewrite of the file, a run or the append
of its record, or after the sweep finished."""


def _start(out: Path, jobs: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(CHILD), str(out), str(RUNS), str(jobs)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _after_a_kill(path: Path) -> dict:
    """What the file holds after a kill: records, a cut last line, broken middle lines, repeats, wrong values."""
    counts = {"records": 0, "cut_last_line": 0, "broken_middle_lines": 0, "repeated": 0, "wrong_results": 0}
    if not path.exists():
        return counts
    lines = path.read_text().splitlines()
    keys = []
    for number, line in enumerate(lines, start=1):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            counts["cut_last_line" if number == len(lines) else "broken_middle_lines"] += 1
            continue
        spec = sweep_child.specs(RUNS)[record["seed"]]
        if record["key"] != spec.key or record["value"] != sweep_child.result_of(spec)["value"]:
            counts["wrong_results"] += 1
        keys.append(record["key"])
    counts["records"] = len(keys)
    counts["repeated"] = len(keys) - len(set(keys))
    return counts


def trial(out: Path, rng: np.random.Generator, jobs: int) -> dict:
    """One trial (module docstring) in the directory ``out``; its counts."""
    specs = sweep_child.specs(RUNS)
    totals = Counter()
    ends = Counter()
    records_at_kills = []
    child_errors = []
    for _ in range(KILLS):
        sweeps = [_start(out, jobs), _start(out, jobs)]
        ready = [process.stdout.readline() for process in sweeps]
        if ready != ["ready\n"] * 2:
            child_errors.append(f"not ready: {ready}")
        time.sleep(rng.uniform(0, LONGEST_DELAY))
        for process in sweeps:
            process.send_signal(signal.SIGKILL)
        for process in sweeps:
            _, err = process.communicate()
            end = {0: "finished", sweep_child.HELD: "refused_by_the_lock", -signal.SIGKILL: "killed"}.get(
                process.returncode)
            if end is None:
                child_errors.append(f"exit {process.returncode}: {err.strip()}")
            ends[end or "other"] += 1
        counts = _after_a_kill(out / RUNS_FILE)
        records_at_kills.append(counts.pop("records"))
        totals.update(counts)
    messages, calls = [], []

    def run(spec):
        calls.append(spec.key)
        return sweep_child.result_of(spec)

    before = {r["key"] for r in read_runs(out / RUNS_FILE, warn=lambda message: None)}
    records = run_sweep(specs, run, out, resume=True, warn=messages.append)
    final = [r["key"] for r in read_runs(out / RUNS_FILE)]
    wanted = sorted(s.key for s in specs)
    right = sum(record["value"] == sweep_child.result_of(spec)["value"]
                and record["fingerprint"] == spec_fingerprint(spec)
                for record, spec in zip(sorted(records, key=lambda r: r["seed"]), specs))
    return {
        **totals, "child_ends": dict(ends), "child_errors": child_errors, "records_at_kills": records_at_kills,
        "missing_before_finish": RUNS - len(before), "rerun": len(calls),
        "rerun_exactly_the_missing": sorted(calls) == sorted(set(wanted) - before),
        "lost": len(set(wanted) - set(final)), "duplicated": len(final) - len(set(final)),
        "wrong_final_records": RUNS - right,
        "other_warnings": [m for m in messages if "not a run record" not in m],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=TRIALS, help=f"number of trials ({TRIALS})")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(15)
    load_before = os.getloadavg()
    cpu = time.process_time()
    children_cpu = os.times()
    results = []
    with tempfile.TemporaryDirectory(prefix="aifgraph-kills-") as root:
        for k in range(args.trials):
            results.append(trial(Path(root, f"trial-{k}"), rng, 2 if k % 4 == 3 else 1))
    after = os.times()
    summed = Counter()
    for result in results:
        summed.update({k: v for k, v in result.items() if isinstance(v, int) and not isinstance(v, bool)})
        summed.update({f"children_{k}": v for k, v in result["child_ends"].items()})
    kills = [n for result in results for n in result["records_at_kills"]]
    failures = [k for k, r in enumerate(results)
                if r["lost"] or r["duplicated"] or r["wrong_final_records"] or r["broken_middle_lines"]
                or r["repeated"] or r["wrong_results"] or r["other_warnings"] or r["child_errors"]
                or not r["rerun_exactly_the_missing"]]
    figures = {
        "trials": args.trials, "runs_per_trial": RUNS, "kill_rounds_per_trial": KILLS, "longest_delay_s": LONGEST_DELAY,
        "totals": dict(summed), "failed_trials": failures,
        "records_on_disk_at_the_kills": {"min": min(kills), "median": float(np.median(kills)), "max": max(kills),
                                         "histogram_by_5": np.histogram(kills, bins=range(0, RUNS + 6, 5))[0].tolist(),
                                         "kills_after_the_sweep_had_finished": sum(n == RUNS for n in kills)},
        "cpu_seconds_self": time.process_time() - cpu,
        "cpu_seconds_children": (after.children_user + after.children_system
                                 - children_cpu.children_user - children_cpu.children_system),
        "load_before": list(load_before), "load_after": list(os.getloadavg()),
    }
    path = write_results("sweep_kills", figures)
    print(json.dumps(figures, indent=1))
    print(f"wrote {path}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
