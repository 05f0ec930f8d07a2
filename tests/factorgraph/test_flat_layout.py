"""The flat layout: shape groups, contiguous message blocks, and the index maps between them."""

import numpy as np

from aifgraph.factorgraph import FactorGraph


def mixed_graph():
    graph = FactorGraph()
    x, y, z = graph.add_variable("x", 2), graph.add_variable("y", 3), graph.add_variable("z", 2)
    graph.add_factor((x, y), np.ones((2, 3)))
    graph.add_factor((z,), np.ones(2))
    graph.add_factor((z, y), np.ones((2, 3)))
    graph.add_factor((x,), np.ones(2))
    return graph


def test_factors_of_one_shape_share_a_group_in_order_of_addition():
    layout = mixed_graph().compile()
    assert [g.shape for g in layout.groups] == [(2, 3), (2,)]
    np.testing.assert_array_equal(layout.groups[0].factors, [0, 2])
    np.testing.assert_array_equal(layout.groups[0].variables, [[0, 1], [2, 1]])


def test_each_group_axis_is_a_contiguous_view_of_the_message_vector():
    layout = mixed_graph().compile()
    messages = np.arange(layout.num_entries, dtype=float)
    block = layout.groups[0].block(messages, 1)
    assert block.shape == (2, 3) and np.shares_memory(block, messages)
    edges = layout.groups[0].edge_start[1] + np.arange(2)
    np.testing.assert_array_equal(block[:, 0], layout.edge_offset[edges])


def test_every_message_entry_points_at_a_state_of_its_variable():
    layout = mixed_graph().compile()
    for e in range(layout.num_edges):
        v = layout.edge_variable[e]
        entries = np.arange(layout.edge_offset[e], layout.edge_offset[e + 1])
        states = np.arange(layout.var_offset[v], layout.var_offset[v + 1])
        np.testing.assert_array_equal(layout.entry_belief[entries], states)


def test_the_edges_of_a_variable_are_listed_together():
    layout = mixed_graph().compile()
    for v in range(layout.num_variables):
        edges = layout.var_edges[layout.var_edge_ptr[v] : layout.var_edge_ptr[v + 1]]
        assert set(edges.tolist()) == set(np.nonzero(layout.edge_variable == v)[0].tolist())


def test_the_tables_are_read_at_every_load():
    graph = mixed_graph()
    layout = graph.compile()
    graph.factors[0].table[0, 0] = 5.0
    assert layout.batches(layout.load_tables())[0][0, 0, 0] == 5.0
