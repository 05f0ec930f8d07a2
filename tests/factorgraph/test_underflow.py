"""``possible=False`` stays a proof when belief propagation's messages underflow in float64.

In exact arithmetic a zero message entry proves its state impossible. In float64 a message whose
entries drift apart rounds its small entries to 0; before the message floor, those zeros spread into
an all-zero belief and BP reported ``possible=False, log_z=-inf`` on models with ``Z > 0`` (UAI 2014
``Pedigree_11`` with its evidence and ``linkage_16``, exact ``ln Z`` -39.64 and -88.8). The
model here fails the same way, in every schedule and both semirings, on four variables.
"""

import numpy as np
import pytest

from aifgraph.factorgraph import FactorGraph

RUN = dict(max_iters=1000, tol=1e-9)


def drifting() -> FactorGraph:
    """Two ternary and two binary variables under four sparse tables (found by a seeded random search
    over small graphs with half their table entries zero): BP's messages never settle, their
    entries drift apart by many orders of magnitude per sweep and reach float64's underflow within
    450 sweeps, in the parallel and the serial schedule. ``Z > 0`` (exact ``ln Z`` = -5.777)."""
    graph = FactorGraph()
    for name, states in (("a", 3), ("b", 3), ("c", 2), ("d", 2)):
        graph.add_variable(name, states)
    graph.add_factor(("c", "a", "d"), np.array([[[0.457, 0.0], [0.0, 0.0], [0.672, 0.0]],
                                                [[0.157, 0.0], [0.0, 0.978], [0.779, 0.0]]]))
    graph.add_factor(("c", "a"), np.array([[0.0, 0.686, 0.0], [0.015, 0.903, 0.058]]))
    graph.add_factor(("b", "d", "c"), np.array([[[0.0, 0.123], [0.777, 0.0]],
                                                [[0.0, 0.0], [0.717, 0.0]],
                                                [[0.0, 0.892], [0.0, 0.0]]]))
    graph.add_factor(("c", "d", "b"), np.array([[[0.957, 0.461, 0.0], [0.0, 0.0, 0.946]],
                                                [[0.53, 0.0, 0.0], [0.799, 0.948, 0.0]]]))
    return graph


def test_the_drifting_model_is_possible():
    graph = drifting()
    assert graph.infer("exact").possible
    assert graph.infer("exact").log_z == pytest.approx(-5.7767, abs=1e-4)


@pytest.mark.parametrize("schedule", ["parallel", "serial"])
@pytest.mark.parametrize("semiring", ["sum", "max"])
def test_bp_whose_messages_underflow_still_gives_a_finite_answer(schedule, semiring):
    result = drifting().infer("bp", schedule=schedule, semiring=semiring, **RUN)
    assert result.possible
    assert np.isfinite(result.log_z)
    assert not result.converged


def test_max_product_on_the_drifting_model_decodes_the_exact_map():
    graph = drifting()
    result = graph.infer("bp", semiring="max", **RUN)
    assert result.map_state() == graph.infer("exact", semiring="max").map_state()


def one_state_left_by_vanishing_factors() -> FactorGraph:
    """One binary variable: two factors ``(1, 1e-300)`` and one ``(0, 1)``. Only state 1 is possible,
    with ``Z = 1e-600``, which float64 cannot hold: the product of the first two underflows to 0
    before the third rules state 0 out, so even the floored messages leave an all-zero belief."""
    graph = FactorGraph()
    graph.add_variable("y", 2)
    graph.add_factor(("y",), np.array([1.0, 1e-300]))
    graph.add_factor(("y",), np.array([1.0, 1e-300]))
    graph.add_factor(("y",), np.array([0.0, 1.0]))
    return graph


@pytest.mark.parametrize("method", ["bp", "exact"])
def test_an_all_zero_belief_that_zero_propagation_does_not_confirm_is_reported_unknown(method):
    """Zero propagation (which ``"meanfield"`` reports) finds state 1 possible. The forest's two passes
    (``"exact"`` here) read out as BP does; NaN says "not known"."""
    graph = one_state_left_by_vanishing_factors()
    assert graph.infer("meanfield").possible
    result = graph.infer(method)
    assert result.possible and not result.converged
    assert np.isnan(result.log_z)


@pytest.mark.parametrize("method", ["bp", "exact"])
def test_max_product_refuses_the_map_of_an_underflowed_run(method):
    result = one_state_left_by_vanishing_factors().infer(method, semiring="max")
    assert result.possible and not result.converged
    with pytest.raises(ValueError, match="no assignment of positive probability"):
        result.map_state()
