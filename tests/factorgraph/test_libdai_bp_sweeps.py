"""``benchmarks/libdai_bp.py`` compares its beliefs after N sweeps with libDAI's after ``maxiter = N``.

libDAI's ``maxiter`` counts full sweeps, and its beliefs are those of the messages after the last one;
the benchmark's side must be the beliefs of sweep N too, the same as ``infer("bp", max_iters=N)``.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from aifgraph.factorgraph import FactorGraph, io

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import libdai_bp  # noqa: E402

ALARM = Path(__file__).parent / "data" / "libdai" / "alarm.fg"


def benchmark_beliefs(graph: FactorGraph, schedule: str, sweeps: int) -> np.ndarray:
    beliefs, iterations = libdai_bp.our_sweeps(libdai_bp.frozen_problem(graph).scaled(), schedule, sweeps)
    assert iterations == sweeps
    return beliefs


@pytest.mark.parametrize("schedule", ["parallel", "serial"])
def test_one_sweep_already_carries_a_single_factor_into_the_belief(schedule):
    """After libDAI's first iteration the message of a lone unary factor is its table."""
    graph = FactorGraph()
    graph.add_variable("x", 2)
    graph.add_factor(("x",), np.array([0.2, 0.8]))
    np.testing.assert_allclose(benchmark_beliefs(graph, schedule, 1), [0.2, 0.8], rtol=1e-15)


@pytest.mark.parametrize("schedule", ["parallel", "serial"])
@pytest.mark.parametrize("sweeps", [1, 3])
def test_n_benchmark_sweeps_give_the_beliefs_of_infer_with_max_iters_n(schedule, sweeps):
    """The same compiled sweeps and read-out, so equal bit for bit (alarm does not converge in 3 sweeps)."""
    graph = io.read_fg(ALARM)
    expected = graph.infer("bp", schedule=schedule, max_iters=sweeps, tol=0.0).beliefs
    np.testing.assert_array_equal(benchmark_beliefs(graph, schedule, sweeps), expected)
