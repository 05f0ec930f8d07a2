"""A sweep process for the kill tests (``test_sweep_kills.py``): ``python sweep_child.py DIR RUNS JOBS`` prints
``ready`` once imported, then resumes a sweep of ``RUNS`` fake runs in ``DIR``; exit code 3 when another process
holds ``DIR``."""

import hashlib
import sys
import time

from aifgraph.experiments.files import Locked
from aifgraph.experiments.sweep import RunSpec, run_sweep

HELD = 3
"""Exit code when another sweep holds the directory."""
RUN_SECONDS = 0.002
"""A fake run takes ``RUN_SECONDS * (seed % 5)``, so that kills land between and inside runs."""


def specs(runs: int) -> list[RunSpec]:
    return [RunSpec("w", "a", seed, 10) for seed in range(runs)]


def result_of(spec: RunSpec) -> dict:
    """The result a run must have on disk (independent of when it was run)."""
    return {"value": hashlib.sha256(spec.key.encode()).hexdigest()[:12]}


def fake_run(spec: RunSpec) -> dict:
    time.sleep(RUN_SECONDS * (spec.seed % 5))
    return result_of(spec)


if __name__ == "__main__":
    out, runs, jobs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    print("ready", flush=True)
    try:
        run_sweep(specs(runs), fake_run, out, resume=True, jobs=jobs, warn=lambda message: None)
    except Locked:
        sys.exit(HELD)
