"""The true transition tensor B*[next, cell, action] and the room graph."""

import numpy as np
import pytest

from aifgraph.envs import (LEFT, N_ACTIONS, STAY, UP, WORLD_NAMES, named_world, parse_layout, random_world,
                           room_graph, true_transitions)

WALLED = parse_layout("0 1 #\n2 3 4\nwalls\n1,0 1,1")


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_every_column_of_b_sums_to_one(name):
    B, cells = true_transitions(named_world(name))
    assert B.shape == (len(cells), len(cells), N_ACTIONS)
    np.testing.assert_array_equal(B.sum(axis=0), np.ones((len(cells), N_ACTIONS)))


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_stay_is_the_identity(name):
    B, cells = true_transitions(named_world(name))
    np.testing.assert_array_equal(B[:, :, STAY], np.eye(len(cells)))


def test_cells_are_the_rooms_in_row_major_order():
    _, cells = true_transitions(WALLED)
    assert cells == [(0, 0), (0, 1), (1, 0), (1, 1), (1, 2)]


def test_b_agrees_with_world_moves():
    B, cells = true_transitions(WALLED)
    for i, cell in enumerate(cells):
        for action in range(N_ACTIONS):
            assert B[cells.index(WALLED.move(cell, action)), i, action] == 1.0


def test_walls_void_and_border_are_self_loops():
    B, cells = true_transitions(WALLED)
    assert B[cells.index((1, 1)), cells.index((1, 1)), LEFT] == 1.0  # wall
    assert B[cells.index((1, 2)), cells.index((1, 2)), UP] == 1.0  # void above
    assert B[cells.index((0, 0)), cells.index((0, 0)), LEFT] == 1.0  # border


def test_room_graph_has_one_edge_per_door():
    graph = room_graph(WALLED)
    assert set(graph.nodes) == set(WALLED.rooms)
    assert {frozenset(edge) for edge in graph.edges} == {
        frozenset(pair) for pair in [((0, 0), (0, 1)), ((0, 0), (1, 0)), ((0, 1), (1, 1)), ((1, 1), (1, 2))]
    }
    assert graph.nodes[(1, 2)] == {"colour": 4, "index": 4}


def test_ground_truth_needs_a_world():
    with pytest.raises(TypeError, match="world must be a World"):
        true_transitions("grid_3x3")


def test_the_dense_tensor_is_refused_for_a_world_too_large_naming_the_sparse_truth():
    world = random_world(65, 64, 4, seed=0)  # 4,160 rooms: 0.64 GiB of float64
    with pytest.raises(ValueError, match=r"4160 rooms would take 0\.6 GiB .* read World\.successors"):
        true_transitions(world)
