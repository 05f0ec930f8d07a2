"""Exact inference (``infer("exact")``, the junction tree) against brute-force enumeration of the joint.

Random graphs with cycles, zeros, evidence, ternary factors, a variable twice in a factor and
repeated growth (:func:`reference_graphs.loopy_graphs`). Tolerance 1e-9: the clique tree and the
enumeration do the same arithmetic in a different order, so they agree to a few ulps times the
graph size; a wrong message or order would be off by amounts of the order of the probabilities.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from reference_graphs import assert_log_z, assert_map, factor_marginal, joint, loopy_graphs, marginal

from aifgraph.factorgraph import FactorGraph

TOLERANCE = 1e-9
SETTINGS = settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(graph=loopy_graphs())
def test_marginals_equal_enumeration(graph):
    p = joint(graph)
    assume(p.sum() > 0)
    result = graph.infer("exact")
    for v in graph.variables:
        np.testing.assert_allclose(result.marginal(v), marginal(p, (v.index,)), atol=TOLERANCE, rtol=0)


@SETTINGS
@given(graph=loopy_graphs())
def test_factor_marginals_equal_enumeration(graph):
    p = joint(graph)
    assume(p.sum() > 0)
    result = graph.infer("exact")
    for factor in graph.factors:
        expected = factor_marginal(p, factor)
        np.testing.assert_allclose(result.factor_marginal(factor), expected, atol=TOLERANCE, rtol=0)


@SETTINGS
@given(graph=loopy_graphs())
def test_log_z_equals_log_of_enumerated_partition_function(graph):
    assert_log_z(graph.infer("exact"), joint(graph), TOLERANCE)


@SETTINGS
@given(graph=loopy_graphs())
def test_map_state_attains_the_enumerated_maximum(graph):
    assert_map(graph.infer("exact", semiring="max"), graph, joint(graph), TOLERANCE)


@SETTINGS
@given(graph=loopy_graphs())
def test_max_marginals_equal_enumerated_max_marginals(graph):
    p = joint(graph)
    assume(p.max() > 0)
    result = graph.infer("exact", semiring="max")
    for v in graph.variables:
        others = tuple(i for i in range(p.ndim) if i != v.index)
        expected = p.max(axis=others) if others else p
        np.testing.assert_allclose(result.marginal(v), expected / expected.sum(), atol=TOLERANCE, rtol=0)


def test_a_variable_twice_in_a_factor_acts_through_the_diagonal():
    """Hand-worked: f(a, a) = [[0.2, 9], [9, 0.8]] only ever sees its diagonal, so P(a) = [0.2, 0.8]
    (loopy BP on the raw table gave [0.239, 0.761] before factors were compiled to their diagonal)."""
    graph = FactorGraph()
    a = graph.add_variable("a", 2)
    graph.add_factor((a, a), np.array([[0.2, 9.0], [9.0, 0.8]]), name="f")
    for method in ("exact", "bp", "meanfield"):
        result = graph.infer(method)
        np.testing.assert_allclose(result.marginal(a), [0.2, 0.8], atol=1e-12, err_msg=method)
        np.testing.assert_allclose(result.factor_marginal("f"), [[0.2, 0.0], [0.0, 0.8]], atol=1e-12)


def test_a_clique_table_too_large_is_conditioned_or_refused_with_its_size_and_variables():
    """K4 of 10-state variables: a 1e4-entry clique. Under 9,999 entries, conditioning on one variable
    leaves a triangle (10 subproblems of 1000 + 100 + 10 clique entries); a work limit below their
    1.11e4 entries is refused with the sizes."""
    graph = FactorGraph()
    nodes = [graph.add_variable(f"v{i}", 10) for i in range(4)]
    for i in range(4):
        for j in range(i + 1, 4):
            graph.add_factor((nodes[i], nodes[j]), np.ones((10, 10)))
    assert graph.infer("exact", max_clique_entries=9_999).log_z == pytest.approx(4 * np.log(10.0))
    refusal = (r"clique table of 1e\+04 entries, above max_clique_entries=9999; "
               r"conditioning on 1 variables \(v0\) gives 10 subproblems of 1110 clique entries each, "
               r"1.11e\+04 in all, above max_conditioned_entries=1e\+04")
    with pytest.raises(ValueError, match=refusal):
        graph.infer("exact", max_clique_entries=9_999, max_conditioned_entries=1e4)
    assert graph.infer("exact", max_clique_entries=10_000).log_z == pytest.approx(4 * np.log(10.0))
