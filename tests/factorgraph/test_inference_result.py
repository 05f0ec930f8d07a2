"""``InferenceResult``: lookups by handle or name, diagnostics, impossible evidence."""

import numpy as np
import pytest

from aifgraph.factorgraph import FactorGraph


@pytest.fixture
def graph():
    graph = FactorGraph()
    x, y = graph.add_variable("x", 2), graph.add_variable("y", 3)
    graph.add_factor((x, y), np.array([[1.0, 2.0, 0.0], [3.0, 1.0, 1.0]]), name="pair")
    return graph


def test_marginals_are_found_by_handle_or_name_and_are_copies(graph):
    result = graph.infer("exact")
    np.testing.assert_array_equal(result.marginal("x"), result.marginal(graph.variable("x")))
    result.marginal("x")[0] = 5.0
    np.testing.assert_allclose(result.marginal("x"), [3 / 8, 5 / 8])


def test_factor_marginal_has_the_table_shape_and_sums_to_one(graph):
    belief = graph.infer("bp").factor_marginal("pair")
    np.testing.assert_allclose(belief, np.array([[1.0, 2.0, 0.0], [3.0, 1.0, 1.0]]) / 8)
    np.testing.assert_array_equal(belief, graph.infer("bp").factor_marginal(graph.factor("pair")))


def test_exact_result_reports_one_final_sweep(graph):
    result = graph.infer("exact")
    assert (result.converged, result.iterations, result.max_change) == (True, 1, 0.0)
    assert result.method == "exact" and result.semiring.name == "sum"


def test_map_state_names_every_variable(graph):
    result = graph.infer("exact", semiring="max")
    assert result.map_state() == {"x": 1, "y": 0}
    assert result.log_z == pytest.approx(np.log(3.0))
    assert result.free_energy is None and result.bethe_free_energy is None


def test_impossible_evidence_gives_log_z_minus_infinity(graph):
    graph.observe("y", np.array([0.0, 0.0, 1.0]))
    graph.add_factor(("x",), np.array([1.0, 0.0]))
    for semiring in ("sum", "max"):
        result = graph.infer("exact", semiring=semiring)
        assert result.log_z == -np.inf
        assert not result.possible


def test_a_variable_from_another_graph_is_refused(graph):
    other = FactorGraph()
    stranger = other.add_variable("x", 2)
    with pytest.raises(ValueError, match="not a variable of the graph this result comes from"):
        graph.infer("exact").marginal(stranger)
