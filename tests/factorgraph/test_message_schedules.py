"""Schedules: the serial sweep's colour classes, the forest, the tree passes, mean-field classes."""

import numpy as np
from reference_graphs import ising_grid

from aifgraph.factorgraph import FactorGraph
from aifgraph.factorgraph.schedule import bp_sweep, forest, meanfield_sweep, tree_sweep


def step_factors(layout, edges):
    return {int(f) for f in layout.edge_factor[edges]}


def test_factors_updated_together_in_a_serial_sweep_share_no_variable():
    layout = ising_grid(4, 4, seed=0).compile()
    covered = set()
    sweep = bp_sweep(layout, "serial")
    for t in range(sweep.num_steps):
        factors = step_factors(layout, sweep.step(t)[1])
        variables = [set(layout.edge_variable[layout.edges_of(f)]) for f in factors]
        assert sum(len(v) for v in variables) == len(set().union(*variables))
        covered |= factors
    assert covered == set(range(layout.num_factors)), "each factor is updated once per sweep"


def test_variables_updated_together_in_a_mean_field_sweep_share_no_factor():
    layout = ising_grid(3, 3, seed=0).compile()
    updated = []
    for step in meanfield_sweep(layout):
        for f in range(layout.num_factors):
            scope = set(layout.edge_variable[layout.edges_of(f)])
            assert len(scope & set(step.variables.tolist())) <= 1
        updated += step.variables.tolist()
    assert sorted(updated) == list(range(layout.num_variables))


def test_a_chain_is_a_forest_rooted_at_its_first_variable():
    graph = FactorGraph()
    a, b, c = (graph.add_variable(n, 2) for n in "abc")
    graph.add_factor((b, c), np.ones((2, 2)))
    graph.add_factor((a, b), np.ones((2, 2)))
    tree = forest(graph.compile())
    np.testing.assert_array_equal(tree.roots, [0])
    np.testing.assert_array_equal(tree.factor_order, [1, 0])
    np.testing.assert_array_equal(tree.depth, [2, 1])
    np.testing.assert_array_equal(tree.parent_axis, [0, 0])


def test_a_factor_with_a_repeated_variable_is_compiled_as_its_diagonal_so_it_closes_no_cycle():
    graph = FactorGraph()
    x = graph.add_variable("x", 2)
    graph.add_factor((x, x), np.array([[1.0, 2.0], [3.0, 4.0]]))
    layout = graph.compile()
    assert forest(layout) is not None
    np.testing.assert_array_equal(layout.batches(layout.load_tables())[0], [[1.0, 4.0]])


def test_the_tree_passes_compute_each_message_exactly_once():
    layout = ising_grid(1, 6, seed=0).compile()
    edges = tree_sweep(layout).edges
    np.testing.assert_array_equal(np.sort(edges), np.arange(layout.num_edges))
