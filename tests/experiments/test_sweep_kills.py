"""Concurrent resumes and ``kill -9`` at random points of seeded trials lose and duplicate nothing.

Each trial starts two sweeps of one directory at once (one holds it, the other is refused or runs after),
kills both with SIGKILL a seeded random delay after they are ready (imported), a few times over, then
finishes the sweep. After every
kill the file holds only whole, distinct records of the sweep (and at most one line cut short, the last);
at the end every run is there exactly once, with its result and fingerprint.
"""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aifgraph.experiments.sweep import RUNS_FILE, read_runs, run_sweep, spec_fingerprint

CHILD = Path(__file__).with_name("sweep_child.py")
sys.path.insert(0, str(CHILD.parent))
import sweep_child  # noqa: E402

TRIALS = 100
RUNS = 30
KILLS = 3
LONGEST_DELAY = 0.15
"""Seconds after the sweeps are ready: a kill lands in the locking, the rewrite of the file, a run or the append
of its record, or after the sweep finished."""


def start(out: Path, jobs: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(CHILD), str(out), str(RUNS), str(jobs)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def check_after_a_kill(path: Path) -> None:
    """Only whole, distinct records of the sweep, each with its result; at most the last line cut short."""
    if not path.exists():
        return
    lines = path.read_text().splitlines()
    keys = []
    for number, line in enumerate(lines, start=1):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            assert number == len(lines), f"line {number} of {len(lines)} is not whole"
            continue
        spec = sweep_child.specs(RUNS)[record["seed"]]
        assert record["key"] == spec.key and record["value"] == sweep_child.result_of(spec)["value"]
        keys.append(record["key"])
    assert len(keys) == len(set(keys)), "a run recorded twice"


@pytest.mark.slow  # about 100 trials of a few sweep processes each: a few minutes
def test_concurrent_resumes_and_kills_at_random_points_lose_and_duplicate_nothing(tmp_path):
    rng = np.random.default_rng(15)
    specs = sweep_child.specs(RUNS)
    for trial in range(TRIALS):
        out = tmp_path / f"trial-{trial}"
        jobs = 2 if trial % 4 == 3 else 1
        for _ in range(KILLS):
            sweeps = [start(out, jobs), start(out, jobs)]
            assert [process.stdout.readline() for process in sweeps] == ["ready\n"] * 2
            time.sleep(rng.uniform(0, LONGEST_DELAY))
            for process in sweeps:
                process.send_signal(signal.SIGKILL)
            for process in sweeps:
                _, err = process.communicate()
                assert process.returncode in (0, sweep_child.HELD, -signal.SIGKILL), err
            check_after_a_kill(out / RUNS_FILE)
        messages, calls = [], []

        def run(spec):
            calls.append(spec.key)
            return sweep_child.result_of(spec)

        before = {r["key"] for r in read_runs(out / RUNS_FILE, warn=lambda message: None)}
        records = run_sweep(specs, run, out, resume=True, warn=messages.append)
        assert all("not a run record" in m for m in messages), messages  # never a repeat or a stale record
        assert sorted(calls) == sorted(s.key for s in specs if s.key not in before)
        assert sorted(r["key"] for r in read_runs(out / RUNS_FILE)) == sorted(s.key for s in specs)
        for record, spec in zip(sorted(records, key=lambda r: r["seed"]), specs):
            assert record["value"] == sweep_child.result_of(spec)["value"]
            assert record["fingerprint"] == spec_fingerprint(spec)
