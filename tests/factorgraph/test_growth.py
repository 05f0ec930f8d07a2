"""Growing a variable: what happens to tables, evidence and beliefs.

The model is a small POMDP-shaped slice: hidden ``s`` (3 states) with a prior ``f(s)``, an
observation ``P(o|s)`` and a transition ``P(s2|s,a)``, plus a loop-closing factor ``f(s2,o)`` for
the loopy variant. ``s`` is grown.
"""

import numpy as np
import pytest
from reference_graphs import joint

from aifgraph.factorgraph import AxisFills, FactorGraph

SEED = 0


def pomdp_slice(states: int = 3, loopy: bool = False, rng_seed: int = SEED):
    rng = np.random.default_rng(rng_seed)
    graph = FactorGraph()
    s = graph.add_variable("s", states)
    o = graph.add_variable("o", 2)
    a = graph.add_variable("a", 2)
    s2 = graph.add_variable("s2", 3)
    graph.add_factor((s,), 0.5 + rng.random(states), name="prior")
    graph.add_conditional(o, (s,), rng.random((2, states)), normalise=True, name="A")
    graph.add_conditional(s2, (s, a), rng.random((3, states, 2)), normalise=True, name="B")
    if loopy:
        graph.add_factor((s2, o), 0.5 + rng.random((3, 2)), name="loop")
    graph.observe(o, 1)
    graph.observe(a, np.array([0.3, 0.7]))
    return graph


def marginals(result, graph):
    return {v.name: result.marginal(v) for v in graph.variables}


@pytest.mark.parametrize("method, loopy", [("exact", False), ("bp", False), ("bp", True)])
def test_zero_growth_leaves_every_belief_unchanged(method, loopy):
    """1e-12: the grown graph runs the same arithmetic plus exact zeros."""
    graph = pomdp_slice(loopy=loopy)
    options = {} if method == "exact" else {"tol": 1e-14, "max_iters": 500}
    before = graph.infer(method, **options)
    graph.grow("s", 2, fill="zero")
    after = graph.infer(method, **options)
    for name, belief in marginals(before, graph).items():
        grown = after.marginal(name)
        np.testing.assert_allclose(grown[: belief.size], belief, atol=1e-12)
        assert np.all(grown[belief.size :] == 0.0)
    assert after.log_z == pytest.approx(before.log_z, abs=1e-12)


def test_zero_growth_gives_new_states_zero_factor_belief():
    graph = pomdp_slice()
    graph.grow("s", 2)
    belief = graph.infer("exact").factor_marginal("B")
    assert belief.shape == (3, 5, 2)
    assert np.all(belief[:, 3:, :] == 0.0)


def test_uniform_growth_equals_a_graph_built_at_the_final_size():
    grown = pomdp_slice()
    tables = {f.name: f.table.copy() for f in grown.factors}
    grown.grow("s", 2, fill="uniform")

    built = FactorGraph()
    s, o, a, s2 = (built.add_variable(n, d) for n, d in (("s", 5), ("o", 2), ("a", 2), ("s2", 3)))
    built.add_factor((s,), np.concatenate([tables["prior"], np.ones(2)]), name="prior")
    built.add_conditional(o, (s,), np.concatenate([tables["A"], np.full((2, 2), 1 / 2)], axis=1), name="A")
    built.add_conditional(s2, (s, a), np.concatenate([tables["B"], np.full((3, 2, 2), 1 / 3)], axis=1), name="B")
    built.observe(o, 1)
    built.observe(a, np.array([0.3, 0.7]))

    for name in tables:
        np.testing.assert_array_equal(grown.factor(name).table, built.factor(name).table)
    expected, result = built.infer("exact"), grown.infer("exact")
    for v in built.variables:
        np.testing.assert_allclose(result.marginal(v.name), expected.marginal(v), atol=1e-15)
    assert result.log_z == pytest.approx(expected.log_z, abs=1e-15)


@pytest.mark.parametrize("fill", ["zero", "uniform"])
def test_growing_one_state_at_a_time_equals_one_big_growth(fill):
    """Exact equality: each growth writes the same constants into the new entries. (Uniform growth
    of a conditional's child would not compose: its new states copy the current mean.)"""
    stepwise, at_once = pomdp_slice(), pomdp_slice()
    for _ in range(40):
        stepwise.grow("s", 1, fill=fill)
    at_once.grow("s", 40, fill=fill)
    for factor in at_once.factors:
        np.testing.assert_array_equal(stepwise.factor(factor.name).table, factor.table)
    assert stepwise.variable("s").num_states == at_once.variable("s").num_states == 43


def test_growth_pads_a_factor_on_every_axis_of_the_variable():
    graph = FactorGraph()
    x = graph.add_variable("x", 2)
    factor = graph.add_factor((x, x), np.array([[1.0, 2.0], [3.0, 4.0]]))
    graph.grow(x, 1, fill="uniform")
    np.testing.assert_array_equal(factor.table, [[1.0, 2.0, 1.0], [3.0, 4.0, 1.0], [1.0, 1.0, 1.0]])


def test_axis_fills_give_each_axis_of_a_repeated_variable_its_own_fill():
    """B[s_next, s_prev, a] growing s: no mass into the new state, uniform successors out of it
    (hand-worked: the new column is uniform over the 3 successors, the old columns are untouched)."""
    graph = FactorGraph()
    s = graph.add_variable("s", 2)
    a = graph.add_variable("a", 2)
    B = np.zeros((2, 2, 2))
    B[:, :, 0] = np.eye(2)
    B[:, :, 1] = [[0.0, 1.0], [1.0, 0.0]]
    factor = graph.add_conditional(s, (s, a), B, name="B")
    graph.grow(s, 1, fill={"B": AxisFills("zero", "uniform")})
    np.testing.assert_array_equal(factor.table[:2, :2], B)
    np.testing.assert_array_equal(factor.table[2, :2], 0.0)
    np.testing.assert_allclose(factor.table[:, 2, :], 1.0 / 3.0)


def test_axis_fills_must_name_one_fill_per_axis_of_the_variable():
    graph = pomdp_slice()
    with pytest.raises(ValueError, match="AxisFills has 2 fills, but s is on 1 axes"):
        graph.grow("s", 1, fill={"A": AxisFills("zero", "uniform")})


def test_per_factor_fills_apply_to_their_factor_and_zero_elsewhere():
    graph = pomdp_slice()
    graph.grow("s", 1, fill={"prior": "uniform", "A": np.array([[0.25], [0.75]])})
    np.testing.assert_array_equal(graph.factor("prior").table[-1:], [1.0])
    np.testing.assert_allclose(graph.factor("A").table[:, -1], [0.25, 0.75])
    np.testing.assert_array_equal(graph.factor("B").table[:, -1, :], 0.0)


def test_a_clamped_variable_stays_clamped_after_growth():
    graph = pomdp_slice()
    graph.observe("s", 2)
    graph.grow("s", 2, fill="uniform")
    np.testing.assert_array_equal(graph.evidence("s"), [0.0, 0.0, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(graph.infer("exact").marginal("s"), [0.0, 0.0, 1.0, 0.0, 0.0])


def test_soft_evidence_gives_new_states_likelihood_zero():
    graph = pomdp_slice()
    graph.observe("s", np.array([0.5, 2.0, 1.0]))
    graph.grow("s", 2, fill="uniform")
    np.testing.assert_array_equal(graph.evidence("s"), [0.5, 2.0, 1.0, 0.0, 0.0])


def test_growth_matches_enumeration_of_the_grown_graph():
    graph = pomdp_slice()
    graph.grow("s", 3, fill="uniform")
    p = joint(graph)
    result = graph.infer("exact")
    for v in graph.variables:
        others = tuple(i for i in range(p.ndim) if i != v.index)
        np.testing.assert_allclose(result.marginal(v), p.sum(axis=others) / p.sum(), atol=1e-12)


def test_a_rejected_fill_leaves_the_graph_unchanged():
    graph = pomdp_slice()
    tables = {f.name: f.table.copy() for f in graph.factors}
    with pytest.raises(ValueError, match="fill for B"):
        graph.grow("s", 1, fill={"A": "uniform", "B": np.ones((2, 2, 2))})
    assert graph.variable("s").num_states == 3
    for factor in graph.factors:
        np.testing.assert_array_equal(factor.table, tables[factor.name])


def test_a_result_is_a_snapshot_unchanged_by_later_growth():
    graph = pomdp_slice()
    result = graph.infer("exact")
    belief = result.marginal("s")
    graph.grow("s", 2, fill="uniform")
    np.testing.assert_array_equal(result.marginal("s"), belief)
