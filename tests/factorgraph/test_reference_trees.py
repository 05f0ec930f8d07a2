"""Belief propagation on random forests against brute-force enumeration of the joint.

On a forest, sum-product BP is exact (marginals, factor marginals, log Z = -Bethe free energy) and
max-product with backtracking finds a true MAP assignment. Loopy BP run on a forest must reach the
same fixed point. Tolerance 1e-9: the engine and the enumeration do the same arithmetic in a
different order, so they agree to a few ulps times the graph size; 1e-9 leaves ample margin while
catching any wrong message (errors there are of order the probabilities themselves).
"""

import numpy as np
import pytest
from reference_graphs import joint, marginal, tree_graphs
from hypothesis import HealthCheck, assume, given, settings

TOLERANCE = 1e-9
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

EXACT = {"method": "exact"}
LOOPY_PARALLEL = {"method": "bp", "schedule": "parallel", "tol": 1e-13, "max_iters": 200}
LOOPY_SERIAL = {"method": "bp", "schedule": "serial", "tol": 1e-13, "max_iters": 200}
DAMPED = {"method": "bp", "schedule": "parallel", "damping": 0.3, "tol": 1e-13, "max_iters": 500}
ALGORITHMS = pytest.mark.parametrize(
    "options",
    [EXACT, LOOPY_PARALLEL, LOOPY_SERIAL, DAMPED],
    ids=["exact", "parallel", "serial", "damped"],
)


def run(graph, options, semiring):
    options = dict(options)
    return graph.infer(options.pop("method"), semiring=semiring, **options)


@ALGORITHMS
@SETTINGS
@given(graph=tree_graphs())
def test_sum_product_marginals_equal_enumeration(graph, options):
    p = joint(graph)
    assume(p.sum() > 0)
    result = run(graph, options, "sum")
    assert result.converged
    for v in graph.variables:
        np.testing.assert_allclose(result.marginal(v), marginal(p, (v.index,)), atol=TOLERANCE, rtol=0)


@ALGORITHMS
@SETTINGS
@given(graph=tree_graphs())
def test_sum_product_factor_marginals_equal_enumeration(graph, options):
    p = joint(graph)
    assume(p.sum() > 0)
    result = run(graph, options, "sum")
    for factor in graph.factors:
        expected = marginal(p, tuple(v.index for v in factor.variables))
        np.testing.assert_allclose(result.factor_marginal(factor), expected, atol=TOLERANCE, rtol=0)


@ALGORITHMS
@SETTINGS
@given(graph=tree_graphs())
def test_log_z_equals_log_of_enumerated_partition_function(graph, options):
    p = joint(graph)
    assume(p.sum() > 0)
    result = run(graph, options, "sum")
    assert result.log_z == pytest.approx(np.log(p.sum()), abs=TOLERANCE)


@SETTINGS
@given(graph=tree_graphs())
def test_bethe_free_energy_is_minus_log_z_on_trees(graph):
    p = joint(graph)
    assume(p.sum() > 0)
    result = run(graph, LOOPY_PARALLEL, "sum")
    assert result.bethe_free_energy == pytest.approx(-np.log(p.sum()), abs=TOLERANCE)
    assert graph.infer("exact").free_energy == pytest.approx(-np.log(p.sum()), abs=TOLERANCE)


@ALGORITHMS
@SETTINGS
@given(graph=tree_graphs())
def test_max_product_map_state_attains_enumerated_maximum(graph, options):
    """Values, not states, are compared: with zeros and clamps, several assignments can tie."""
    p = joint(graph)
    assume(p.max() > 0)
    result = run(graph, options, "max")
    state = result.map_state()
    value = p[tuple(state[v.name] for v in graph.variables)]
    assert np.log(value) == pytest.approx(np.log(p.max()), abs=TOLERANCE)
    assert result.log_z == pytest.approx(np.log(p.max()), abs=TOLERANCE)


@SETTINGS
@given(graph=tree_graphs(evidence=False))
def test_max_marginals_equal_enumerated_max_marginals(graph):
    p = joint(graph)
    assume(p.max() > 0)
    result = graph.infer("exact", semiring="max")
    for v in graph.variables:
        others = tuple(i for i in range(p.ndim) if i != v.index)
        expected = p.max(axis=others) if others else p
        np.testing.assert_allclose(result.marginal(v), expected / expected.sum(), atol=TOLERANCE, rtol=0)


def test_map_backtracking_is_consistent_under_ties():
    """x != y with all-tied max-marginals: per-variable argmax would give (0, 0), of value 0."""
    from aifgraph.factorgraph import FactorGraph

    graph = FactorGraph()
    x, y = graph.add_variable("x", 2), graph.add_variable("y", 2)
    graph.add_factor((x, y), np.array([[0.0, 1.0], [1.0, 0.0]]))
    result = graph.infer("exact", semiring="max")
    np.testing.assert_allclose(result.marginal(x), [0.5, 0.5])
    assert result.map_state() in ({"x": 0, "y": 1}, {"x": 1, "y": 0})
    assert result.log_z == 0.0
