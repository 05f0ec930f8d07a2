"""The scoring of docs/paper_agent.md section 5, on hand-made worlds and models."""

import numpy as np
import pytest

from aifgraph.envs import parse_layout
from aifgraph.experiments.scoring import (
    ScoringConfig,
    believed_transitions,
    clean_map,
    first_step_all_visited,
    map_errors,
    most_frequent_state,
    structure_learned,
    true_transitions_believed,
)

LEFT, RIGHT, STAY = 0, 1, 2


def corridor_successors() -> np.ndarray:
    """Two cells side by side, actions LEFT, RIGHT, STAY: ``successors[cell, action]``."""
    successors = np.zeros((2, 3), dtype=np.int64)
    successors[:, LEFT] = 0  # LEFT from cell 0 bumps the wall
    successors[:, RIGHT] = 1  # RIGHT from cell 1 bumps the wall
    successors[:, STAY] = [0, 1]
    return successors


def perfect_model(cell_to_state, n_states: int) -> np.ndarray:
    """A model over ``n_states`` that holds the corridor exactly on the states of ``cell_to_state``."""
    successors = corridor_successors()
    B = np.full((n_states, n_states, 3), 1.0 / n_states)
    for cell, state in enumerate(cell_to_state):
        for action in range(3):
            B[:, state, action] = 0.0
            B[cell_to_state[successors[cell, action]], state, action] = 1.0
    return B


CELL_TO_STATE = np.array([2, 0])


def test_a_perfect_model_on_permuted_states_has_learned_the_structure():
    assert structure_learned(perfect_model(CELL_TO_STATE, 3), CELL_TO_STATE, corridor_successors())


def test_one_transition_below_the_threshold_fails():
    B = perfect_model(CELL_TO_STATE, 3)
    # the wall self-loop LEFT at cell 0 (state 2) gets 0.55 < 0.6, the rest of its column elsewhere
    B[:, 2, LEFT] = [0.45, 0.0, 0.55]
    assert not structure_learned(B, CELL_TO_STATE, corridor_successors())
    believed = true_transitions_believed(B, CELL_TO_STATE, corridor_successors())
    assert not believed[0, LEFT]
    assert np.delete(believed.ravel(), LEFT).all()


def test_the_threshold_is_inclusive():
    B = perfect_model(CELL_TO_STATE, 3)
    B[:, 2, LEFT] = [0.4, 0.0, 0.6]
    assert structure_learned(B, CELL_TO_STATE, corridor_successors(), ScoringConfig(threshold=0.6))


def test_a_wrong_cell_mapping_fails():
    assert not structure_learned(perfect_model(CELL_TO_STATE, 3), np.array([0, 2]), corridor_successors())


def test_two_cells_on_one_state_fail_even_when_its_transitions_look_right():
    B = np.zeros((1, 1, 3))
    B[0, 0, :] = 1.0  # one state looping on itself under every action
    assert not structure_learned(B, np.array([0, 0]), corridor_successors())


def test_an_unvisited_cell_fails():
    assert not structure_learned(perfect_model(CELL_TO_STATE, 3), np.array([2, -1]), corridor_successors())


def test_most_frequent_state_takes_the_majority_and_breaks_ties_low():
    cells = np.array([0, 0, 0, 1, 1, 2])
    states = np.array([5, 3, 5, 4, 1, 7])
    np.testing.assert_array_equal(most_frequent_state(cells, states, n_cells=4), [5, 1, 7, -1])


def test_rooms_discovered_is_the_step_of_the_last_first_visit():
    assert first_step_all_visited(np.array([0, 0, 1, 0, 2, 1]), n_cells=3) == 4
    assert first_step_all_visited(np.array([0, 1, 1]), n_cells=3) is None


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: structure_learned(np.ones((3, 3, 2)), CELL_TO_STATE, corridor_successors()), "actions"),
        (lambda: structure_learned(np.ones((3, 3, 3)), np.array([0, 5]), corridor_successors()), "cell_to_state"),
        (lambda: structure_learned(np.ones((3, 3, 3)), CELL_TO_STATE, np.full((2, 3), 0.5)), "integers"),
        (lambda: structure_learned(np.ones((3, 3, 3)), CELL_TO_STATE, np.full((2, 3), 2)), "successors"),
        (lambda: structure_learned(np.full((3, 3, 3), np.nan), CELL_TO_STATE, corridor_successors()), "NaN"),
        (lambda: believed_transitions(np.ones((3, 3, 3)), threshold=0.0), "threshold"),
        (lambda: most_frequent_state(np.array([0, 1]), np.array([0]), 2), "same length"),
        (lambda: first_step_all_visited(np.array([0, 3]), 2), "cells"),
    ],
)
def test_bad_inputs_raise_naming_the_argument(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_map_errors_count_a_room_mapped_twice_and_the_false_edge_it_makes():
    """A 1x3 corridor (cells 0-1-2). The agent believed state 3 while in cell 2 after believing 2 there (a
    room mapped twice), and believes RIGHT from cell 1's state leads to state 3 (true) and LEFT from state 3
    leads to state 0 (false: LEFT from cell 2 reaches cell 1)."""
    world = parse_layout("0 1 2")
    n = 4
    B = np.zeros((n, n, 5))
    B[np.arange(n), np.arange(n), :] = 1.0  # every move a self-loop ...
    B[:, 1, 1] = np.eye(n)[3]  # ... but RIGHT from state 1 (cell 1) reaches state 3 (cell 2): a true edge
    B[:, 3, 0] = np.eye(n)[0]  # LEFT from state 3 (cell 2) reaches state 0 (cell 0): false
    cells = [0, 1, 2, 2, 2]
    states = [0, 1, 2, 3, 3]
    errors = map_errors(B, cells, states, world.successors)
    assert errors["rooms_mapped_twice"] == 1 and errors["states_placed"] == 4
    # false: LEFT 3 -> 0, and the self-loops that claim a wall where there is a door: state 0 RIGHT,
    # state 1 LEFT, state 2 LEFT (state 1's RIGHT and state 3's LEFT are not self-loops)
    open_self_loops = 3
    assert errors["false_edges"] == 1 + open_self_loops


def test_map_errors_leave_out_the_steps_placed_in_no_state():
    """``-1`` (UNMAPPED) at a step: the agent places it in no room of its map. The errors are those of the
    other steps alone; here the steps left out are the only ones that would map cell 2 twice."""
    world = parse_layout("0 1 2")
    n = 3
    B = np.zeros((n, n, 5))
    B[np.arange(n), np.arange(n), :] = 1.0
    cells = [0, 1, 2, 2, 2]
    with_unmapped = map_errors(B, cells, [0, 1, 2, -1, -1], world.successors)
    assert with_unmapped == map_errors(B, cells[:3], [0, 1, 2], world.successors)
    assert map_errors(B, cells, [0, 1, 2, 1, 1], world.successors)["rooms_mapped_twice"] == 1
    with pytest.raises(ValueError, match="states must be"):
        map_errors(B, cells, [0, 1, 2, -2, 0], world.successors)


# The clean map beside the paper's criterion, on the two-cell corridor: cell 0's state is 2, cell 1's is 0
# (CELL_TO_STATE); cells[t] and states[t] are the true cell and the agent's most probable state at step t.
CORRIDOR_WALK = [0, 1, 1, 0, 1]


def test_a_map_of_one_state_per_room_without_a_false_edge_is_clean_and_learned_by_both_criteria():
    B = perfect_model(CELL_TO_STATE, 3)
    errors = map_errors(B, CORRIDOR_WALK, CELL_TO_STATE[CORRIDOR_WALK], corridor_successors())
    assert errors == {"rooms_mapped_twice": 0, "false_edges": 0, "states_placed": 2}
    assert clean_map(errors, n_rooms=2)
    assert structure_learned(B, CELL_TO_STATE, corridor_successors())


def test_a_room_mapped_twice_passes_the_papers_criterion_but_the_map_is_not_clean():
    """State 1 also stands for cell 1 (the agent believed it there at the last step); its own transitions are
    uniform, below the threshold, so it makes no false edge. The paper's criterion reads only the states of
    CELL_TO_STATE, and passes."""
    B = perfect_model(CELL_TO_STATE, 3)  # state 1's columns stay uniform (1/3 < 0.6)
    errors = map_errors(B, CORRIDOR_WALK, [2, 0, 0, 2, 1], corridor_successors())
    assert errors == {"rooms_mapped_twice": 1, "false_edges": 0, "states_placed": 3}
    assert structure_learned(B, CELL_TO_STATE, corridor_successors())
    assert not clean_map(errors, n_rooms=2)


def test_a_duplicate_state_with_a_false_edge_passes_the_papers_criterion_but_the_map_is_not_clean():
    """The duplicate state 1 of cell 1 believes RIGHT leads to cell 0's state 2 (RIGHT from cell 1 bumps the
    wall): a false edge the paper's criterion never reads."""
    B = perfect_model(CELL_TO_STATE, 3)
    B[:, 1, RIGHT] = np.eye(3)[2]
    errors = map_errors(B, CORRIDOR_WALK, [2, 0, 0, 2, 1], corridor_successors())
    assert errors["rooms_mapped_twice"] == 1 and errors["false_edges"] == 1
    assert structure_learned(B, CELL_TO_STATE, corridor_successors())
    assert not clean_map(errors, n_rooms=2)


def test_a_false_edge_between_the_rooms_own_states_makes_the_map_not_clean():
    """One state per room, but RIGHT from cell 0's state is believed to stay (a door taken for a wall)."""
    B = perfect_model(CELL_TO_STATE, 3)
    B[:, 2, RIGHT] = np.eye(3)[2]
    errors = map_errors(B, CORRIDOR_WALK, CELL_TO_STATE[CORRIDOR_WALK], corridor_successors())
    assert errors == {"rooms_mapped_twice": 0, "false_edges": 1, "states_placed": 2}
    assert not clean_map(errors, n_rooms=2)


def test_a_room_without_a_state_standing_for_it_makes_the_map_not_clean():
    errors = map_errors(perfect_model(CELL_TO_STATE, 3), [0, 0], [2, 2], corridor_successors())
    assert errors == {"rooms_mapped_twice": 0, "false_edges": 0, "states_placed": 1}
    assert not clean_map(errors, n_rooms=2)


@pytest.mark.parametrize("errors, n_rooms, message", [
    ({"rooms_mapped_twice": 0, "false_edges": 0, "states_placed": 2}, 0, "n_rooms"),
    ({"rooms_mapped_twice": 0, "false_edges": 0}, 2, "states_placed"),
])
def test_clean_map_refuses_what_is_not_map_errors_counts_of_a_world(errors, n_rooms, message):
    with pytest.raises(ValueError, match=message):
        clean_map(errors, n_rooms)
