"""Loopy max-product decodes a consistent assignment, or says it found none; ``possible`` means one thing.

The reference is brute-force enumeration of the joint (:mod:`reference_graphs`).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from reference_graphs import ising_grid, joint, loopy_graphs

from aifgraph.factorgraph import FactorGraph, bp

SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
METHODS = ("exact", "bp", "meanfield")


def max_product_bug() -> FactorGraph:
    """libDAI's ``tests/maxprodbug.fg``: x1 = x2, x3 free of x1, x3 != x2. Every max-marginal is
    uniform, so each variable's own first maximiser gives (0, 0, 0), of probability zero."""
    graph = FactorGraph()
    x1, x2, x3 = (graph.add_variable(f"x{i}", 2) for i in (1, 2, 3))
    graph.add_factor((x1, x2), np.eye(2))
    graph.add_factor((x1, x3), np.ones((2, 2)))
    graph.add_factor((x2, x3), 1.0 - np.eye(2))
    return graph


def frustrated_triangle() -> FactorGraph:
    """Three binary variables, pairwise different: no assignment is possible, yet every pair is."""
    graph = FactorGraph()
    nodes = [graph.add_variable(f"x{i}", 2) for i in range(3)]
    for i in range(3):
        graph.add_factor((nodes[i], nodes[(i + 1) % 3]), 1.0 - np.eye(2))
    return graph


@pytest.mark.parametrize("schedule", ["parallel", "serial"])
def test_max_product_decodes_a_true_map_on_libdais_max_product_bug(schedule):
    graph = max_product_bug()
    result = graph.infer("bp", semiring="max", schedule=schedule)
    state = result.map_state()
    assert state["x1"] == state["x2"] != state["x3"]
    assert result.log_z == 0.0


def test_sequential_decoding_runs_at_most_max_iters_sweeps_beside_one_per_clamp(monkeypatch):
    """A frustrated 4x4 grid (J ~ N(0, 1), seed found by search) on which parallel max-product never
    converges and its max-marginals tie, so decoding clamps variables one by one. Re-running each
    clamp until converged cost ``max_iters`` sweeps per clamp; the re-runs now share one budget."""
    graph = ising_grid(4, 4, seed=84, coupling_scale=1.0)
    sweeps, run_sweeps = [], bp.run_sweeps

    def counted(*arguments):
        change, iterations = run_sweeps(*arguments)
        sweeps.append(iterations)
        return change, iterations

    monkeypatch.setattr(bp, "run_sweeps", counted)
    result = graph.infer("bp", semiring="max", max_iters=100)
    clamps = len(sweeps) - 1
    assert not result.converged and clamps > 1
    assert sum(sweeps[1:]) <= 100 + clamps
    state = result.map_state()
    assert joint(graph)[tuple(state[v.name] for v in graph.variables)] > 0


def test_map_state_refuses_when_sequential_decoding_finds_no_possible_assignment():
    result = frustrated_triangle().infer("bp", semiring="max")
    assert result.possible and result.log_z == -np.inf
    with pytest.raises(ValueError, match="decoded no assignment of positive probability"):
        result.map_state()


@SETTINGS
@given(graph=loopy_graphs())
def test_loopy_max_product_never_returns_an_assignment_of_probability_zero(graph):
    p = joint(graph)
    result = graph.infer("bp", semiring="max", max_iters=200)
    try:
        state = result.map_state()
    except ValueError:
        return
    assert p[tuple(state[v.name] for v in graph.variables)] > 0


@settings(SETTINGS, max_examples=200)
@given(graph=loopy_graphs())
def test_every_method_reports_impossible_only_when_the_joint_is_zero(graph):
    """``possible=False`` is a proof in every method; exact inference also finds every impossibility."""
    zero = joint(graph).sum() == 0
    for method in METHODS:
        result = graph.infer(method)
        assert result.possible or zero, method
    assert graph.infer("exact").possible == (not zero)


@pytest.mark.parametrize("method", METHODS)
def test_evidence_a_table_forbids_is_impossible_in_every_method(method):
    graph = FactorGraph()
    y = graph.add_variable("y", 2)
    graph.add_factor((y,), np.array([1.0, 0.0]))
    graph.observe(y, 1)
    assert not graph.infer(method).possible


@pytest.mark.parametrize("method", ["bp", "meanfield"])
def test_zeros_written_into_a_table_between_two_calls_are_seen(method):
    """The layout keeps the last zero propagation with the support it ran on; an in-place edit that
    changes the support (and one that restores it) must not reuse it."""
    graph = FactorGraph()
    y, z = graph.add_variable("y", 2), graph.add_variable("z", 2)
    factor = graph.add_factor((y, z), np.ones((2, 2)))
    graph.add_factor((y, z), np.ones((2, 2)))
    graph.observe(y, 1)
    assert graph.infer(method).possible
    factor.table[1, :] = 0.0
    assert not graph.infer(method).possible
    factor.table[1, :] = 1.0
    assert graph.infer(method).possible


def test_zero_propagation_misses_the_frustrated_triangle_that_exact_inference_proves_impossible():
    graph = frustrated_triangle()
    assert graph.infer("bp").possible and graph.infer("meanfield").possible
    assert not graph.infer("exact").possible
