"""Exact inference above the clique limit (conditioning on a cutset) against brute-force enumeration.

The random loopy graphs of :func:`reference_graphs.loopy_graphs` (zeros, clamps, soft evidence, a
variable twice in a factor, grown tables) are solved under a clique limit so small that no order
fits, so every answer is a combination of subproblems: log Z by log-sum-exp, (max-)marginals and
factor beliefs as weighted mixtures, the MAP as the best subproblem's. A wrong weight, a missing
subproblem or a belief placed at the wrong cutset state is off by the order of the probabilities;
the tolerance is the junction tree's own (test_exact_brute_force: the same arithmetic reordered).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from reference_graphs import assert_log_z, assert_map, factor_marginal, joint, loopy_graphs, marginal

from aifgraph.factorgraph import FactorGraph
from aifgraph.factorgraph.conditioning import conditioning
from aifgraph.factorgraph.elimination import EliminationConfig, clique_tree_within
from aifgraph.factorgraph.schedule import forest

TOLERANCE = 1e-9
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def conditioned(draw):
    """A loopy graph and a clique limit under which no order fits (at least its largest variable's
    states, so that some cutset does)."""
    graph = draw(loopy_graphs())
    layout = graph.compile()
    assume(forest(layout) is None)
    largest = int(layout.num_states.max())
    needed = int(graph.clique_tree().largest_clique_entries)
    assume(needed > largest)
    limit = draw(st.integers(largest, needed - 1))
    assert clique_tree_within(layout, EliminationConfig(), limit) is None
    return graph, limit


@SETTINGS
@given(case=conditioned())
def test_log_z_equals_the_enumerated_partition_function(case):
    graph, limit = case
    assert_log_z(graph.infer("exact", max_clique_entries=limit), joint(graph), TOLERANCE)


@SETTINGS
@given(case=conditioned())
def test_marginals_and_factor_marginals_equal_enumeration(case):
    graph, limit = case
    p = joint(graph)
    assume(p.sum() > 0)
    result = graph.infer("exact", max_clique_entries=limit)
    for v in graph.variables:
        np.testing.assert_allclose(result.marginal(v), marginal(p, (v.index,)), atol=TOLERANCE, rtol=0)
    for factor in graph.factors:
        np.testing.assert_allclose(result.factor_marginal(factor), factor_marginal(p, factor), atol=TOLERANCE,
                                   rtol=0)


@SETTINGS
@given(case=conditioned())
def test_map_state_attains_the_enumerated_maximum(case):
    graph, limit = case
    assert_map(graph.infer("exact", semiring="max", max_clique_entries=limit), graph, joint(graph), TOLERANCE)


@SETTINGS
@given(case=conditioned())
def test_max_marginals_and_factor_max_marginals_equal_enumeration(case):
    graph, limit = case
    p = joint(graph)
    assume(p.max() > 0)
    result = graph.infer("exact", semiring="max", max_clique_entries=limit)
    for v in graph.variables:
        others = tuple(i for i in range(p.ndim) if i != v.index)
        expected = p.max(axis=others) if others else p
        np.testing.assert_allclose(result.marginal(v), expected / expected.sum(), atol=TOLERANCE, rtol=0)
    for factor in graph.factors:
        distinct = list(dict.fromkeys(v.index for v in factor.variables))
        others = tuple(i for i in range(p.ndim) if i not in distinct)
        expected = np.transpose(p.max(axis=others) if others else p, np.argsort(np.argsort(distinct)))
        if len(distinct) == len(factor.variables):
            np.testing.assert_allclose(result.factor_marginal(factor), expected / expected.sum(), atol=TOLERANCE,
                                       rtol=0)


def triangle_of_triangles(states: int = 3) -> FactorGraph:
    """Six ``states``-state variables, every pair joined (K6): one clique of ``states**6`` entries."""
    graph = FactorGraph()
    nodes = [graph.add_variable(f"v{i}", states) for i in range(6)]
    rng = np.random.default_rng(0)
    for i in range(6):
        for j in range(i + 1, 6):
            graph.add_factor((nodes[i], nodes[j]), 0.5 + rng.random((states, states)))
    return graph


def test_progress_counts_every_subproblem():
    graph = triangle_of_triangles()
    calls = []
    graph.infer("exact", max_clique_entries=3**4, progress=lambda done, total: calls.append((done, total)))
    assert conditioning(_problem(graph), 3**4, EliminationConfig()).subproblems == 9
    assert calls == [(done, 9) for done in range(1, 10)]
    unconditioned = []
    graph.infer("exact", progress=lambda done, total: unconditioned.append(done))
    assert unconditioned == []


def test_an_observed_variable_is_conditioned_on_without_a_subproblem():
    """Clamping v0 leaves K5 (3**5 entries): under that limit the cutset is v0 alone, one subproblem."""
    graph = triangle_of_triangles()
    graph.observe("v0", 1)
    plan = conditioning(_problem(graph), 3**5, EliminationConfig())
    assert plan.cutset.tolist() == [0] and plan.subproblems == 1
    p = joint(graph)
    result = graph.infer("exact", max_clique_entries=3**5)
    assert result.log_z == pytest.approx(np.log(p.sum()), abs=TOLERANCE)


def test_soft_evidence_with_zeros_enumerates_only_the_allowed_states():
    graph = triangle_of_triangles()
    graph.observe("v0", np.array([0.0, 2.0, 0.5]))
    plan = conditioning(_problem(graph), 3**5, EliminationConfig())
    assert plan.subproblems == 2 and plan.allowed[0].tolist() == [1, 2]
    result = graph.infer("exact", max_clique_entries=3**5)
    assert result.log_z == pytest.approx(np.log(joint(graph).sum()), abs=TOLERANCE)


def _problem(graph: FactorGraph):
    """The problem ``infer`` would freeze (tables and evidence of the graph now)."""
    from aifgraph.factorgraph.evidence import flat_evidence
    from aifgraph.factorgraph.layout import Problem

    layout = graph.compile()
    evidence = flat_evidence(layout, {v.index: graph.evidence(v) for v in graph.variables
                                      if graph.evidence(v) is not None})
    return Problem(layout, layout.load_tables(), evidence, tuple(graph.variables), tuple(graph.factors))
