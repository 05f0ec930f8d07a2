"""Building a ``FactorGraph``: handles, names, lookups, evidence, compilation and its cache."""

import numpy as np
import pytest
from reference_graphs import joint, marginal

from aifgraph.factorgraph import FactorGraph


@pytest.fixture
def graph():
    graph = FactorGraph()
    s, o = graph.add_variable("s", 3), graph.add_variable("o", 2)
    graph.add_factor((s,), np.array([1.0, 2.0, 3.0]))
    graph.add_conditional(o, (s,), np.array([[0.9, 0.5, 0.1], [0.1, 0.5, 0.9]]))
    return graph


def test_add_variable_returns_a_handle_found_again_by_name(graph):
    x = graph.add_variable("x", 4)
    assert graph.variable("x") is x
    assert (x.name, x.num_states, x.index) == ("x", 4, 2)


def test_factors_get_readable_default_names(graph):
    assert [f.name for f in graph.factors] == ["f(s)", "P(o|s)"]
    again = graph.add_factor(("s",), np.ones(3))
    assert again.name == "f(s)#1"
    assert graph.factor("f(s)#1") is again


def test_factors_of_lists_each_touching_factor_once_in_order_of_addition(graph):
    pair = graph.add_factor(("s", "s"), np.ones((3, 3)))
    assert [f.name for f in graph.factors_of("s")] == ["f(s)", "P(o|s)", pair.name]
    assert [f.name for f in graph.factors_of("o")] == ["P(o|s)"]


def test_a_clamp_is_stored_as_a_one_hot_vector(graph):
    graph.observe("s", 1)
    np.testing.assert_array_equal(graph.evidence("s"), [0.0, 1.0, 0.0])
    assert graph.evidence("o") is None


def test_clear_evidence_removes_one_or_all(graph):
    graph.observe("s", 1)
    graph.observe("o", 0)
    graph.clear_evidence("s")
    assert graph.evidence("s") is None and graph.evidence("o") is not None
    graph.clear_evidence()
    assert graph.evidence("o") is None


def test_clamping_conditions_the_posterior(graph):
    graph.observe("o", 1)
    p = joint(graph)
    np.testing.assert_allclose(graph.infer("exact").marginal("s"), marginal(p, (0,)), atol=1e-15)
    np.testing.assert_allclose(marginal(p, (0,)), np.array([0.1, 1.0, 2.7]) / 3.8)


def test_log_z_includes_the_scale_of_soft_evidence(graph):
    graph.observe("o", np.array([1.0, 1.0]))
    unscaled = graph.infer("exact").log_z
    graph.observe("o", np.array([2.0, 2.0]))
    assert graph.infer("exact").log_z == pytest.approx(unscaled + np.log(2.0), abs=1e-14)


def test_the_compiled_layout_is_cached_until_the_structure_changes(graph):
    layout = graph.compile()
    graph.observe("s", 0)
    assert graph.compile() is layout
    graph.add_variable("x", 2)
    assert graph.compile() is not layout


def test_learning_between_two_inferences_is_seen():
    graph = FactorGraph()
    s, o = graph.add_variable("s", 2), graph.add_variable("o", 2)
    likelihood = graph.add_conditional(o, (s,), counts=np.ones((2, 2)))
    graph.observe(o, 0)
    np.testing.assert_allclose(graph.infer("exact").marginal(s), [0.5, 0.5])
    likelihood.learn(np.array([[3.0, 0.0], [0.0, 0.0]]))
    np.testing.assert_allclose(graph.infer("exact").marginal(s), [0.8 / 1.3, 0.5 / 1.3])


def test_a_variable_of_very_high_degree_does_not_underflow():
    """1200 factors: the product of their normalised messages, 2**-1199, is 0 in float64 without
    rescaling, and every message into the factors would be 0/0. Z = 2 * 2**1200."""
    graph = FactorGraph()
    x = graph.add_variable("x", 2)
    for _ in range(1200):
        graph.add_factor((x,), np.array([2.0, 2.0]))
    for method in ("exact", "bp"):
        result = graph.infer(method)
        np.testing.assert_allclose(result.marginal(x), [0.5, 0.5])
        assert result.log_z == pytest.approx(1201 * np.log(2.0), rel=1e-12)
