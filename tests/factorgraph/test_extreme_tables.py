"""Finite tables and evidence near the ends of the float range: 1e308 and 1e-310 (subnormal).

Every method divides each table and evidence vector by its largest entry before passing messages,
and normalises by dividing by the total, so nothing overflows to inf or NaN. The expected values are
worked by hand: ``Z = 1e308 * 1e308 * 1e-310 * 1e308 * (1 + 1 + 1 + 1.5)``, and ``P(x) = [2, 2.5] / 4.5``.
"""

import numpy as np
import pytest

from aifgraph.factorgraph import FactorGraph

LOG_Z = 3 * np.log(1e308) + np.log(1e-310) + np.log(4.5)
LOG_MAX = 3 * np.log(1e308) + np.log(1e-310) + np.log(1.5)


def extreme_graph() -> FactorGraph:
    graph = FactorGraph()
    x, y = graph.add_variable("x", 2), graph.add_variable("y", 2)
    graph.add_factor((x,), np.array([1e308, 1e308]))
    graph.add_factor((x, y), np.array([[1e308, 1e308], [1e308, 1.5e308]]))
    graph.add_factor((y,), np.array([1e-310, 1e-310]))
    graph.observe(y, np.array([1e308, 1e308]))
    return graph


@pytest.mark.parametrize("method", ["exact", "bp"])
def test_marginals_and_log_z_are_exact(method):
    result = extreme_graph().infer(method)
    assert result.possible
    np.testing.assert_allclose(result.marginal("x"), [2 / 4.5, 2.5 / 4.5], rtol=1e-12)
    assert result.log_z == pytest.approx(LOG_Z, rel=1e-12)


@pytest.mark.parametrize("method", ["exact", "bp"])
def test_max_product_finds_the_map_and_its_value(method):
    result = extreme_graph().infer(method, semiring="max")
    assert result.map_state() == {"x": 1, "y": 1}
    assert result.log_z == pytest.approx(LOG_MAX, rel=1e-12)


def test_mean_field_beliefs_are_finite_and_normalised():
    result = extreme_graph().infer("meanfield")
    assert result.possible and np.isfinite(result.log_z)
    np.testing.assert_allclose(result.beliefs.reshape(2, 2).sum(axis=1), 1.0, rtol=1e-12)
