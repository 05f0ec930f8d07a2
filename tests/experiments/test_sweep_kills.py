"""Concurrent resumes and ``kill -9`` at random points of 100 seeded trials lose and duplicate nothing.

Each trial (``benchmarks/sweep_kills.py``'s :func:`trial`, which also records the counts in
``benchmarks/results/sweep_kills.json``) starts two sweeps of one directory at once (one holds it, the other is
refused or runs after), kills both with SIGKILL a seeded random delay after they are ready (imported), a few
times over, then finishes the sweep. After every kill the file holds only whole, distinct records of the sweep
(and at most one line cut short, the last); at the end every run is there exactly once, with its result and
fingerprint, and only the missing runs were done again.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import sweep_kills  # noqa: E402


@pytest.mark.slow  # about 100 trials of a few sweep processes each: a few minutes
def test_concurrent_resumes_and_kills_at_random_points_lose_and_duplicate_nothing(tmp_path):
    rng = np.random.default_rng(15)
    for k in range(sweep_kills.TRIALS):
        result = sweep_kills.trial(tmp_path / f"trial-{k}", rng, 2 if k % 4 == 3 else 1)
        bad = {name: result[name] for name in ("broken_middle_lines", "repeated", "wrong_results", "lost",
                                               "duplicated", "wrong_final_records", "other_warnings",
                                               "child_errors") if result[name]}
        assert not bad and result["rerun_exactly_the_missing"], (k, result)
        assert result["rerun"] == result["missing_before_finish"]
