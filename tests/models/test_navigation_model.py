"""The pose-state-observation model with our rules (`IMPROVED`): growth by imagination, counts and beliefs
worked by hand. The authors' rules (`PAPER`) are worked in `test_navigation_paper_agent.py`."""

from dataclasses import replace

import numpy as np
import pytest

from aifgraph.envs.layout import parse_layout
from aifgraph.envs.named_worlds import named_world
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import EXPLORER, IMPROVED
from aifgraph.models.navigation.localisation import evidence, posterior
from aifgraph.models.navigation.model import DOWN, LEFT, RIGHT, STAY, UP


def observe(world, cell):
    return {"colour": world.colour(cell), "doors": world.open_moves(cell)}


def drive(world, start, agent, steps):
    """Run ``agent`` in ``world`` from ``start``; returns the cells visited (step 0 first)."""
    cell, cells = start, [start]
    for _ in range(steps):
        cell = world.move(cell, agent.step(observe(world, cell)))
        cells.append(cell)
    return cells


def test_the_start_state_is_certain_on_the_first_colour_and_pose():
    agent = NavigationAgent(IMPROVED, seed=0)
    agent.step({"colour": 3, "doors": np.zeros(4, dtype=bool)})
    model = agent.model
    assert model.num_states == 1 and model.colours == [3]
    assert model.A_o.table.tolist() == [[1.0]]
    assert model.pose_tensor().tolist() == [[1.0]]


def test_one_corridor_of_two_rooms_step_by_step():
    """A 1x2 corridor (colours 0, 1) from the left room; every count below is worked by hand from the
    paper's rates (10 / 7 / 10 / 5 / 3, A rate 1) and the priors (self-loop 1, colour 0.01)."""
    world = parse_layout("0 1")
    agent = NavigationAgent(IMPROVED, seed=0)
    action = agent.step(observe(world, (0, 0)))
    model = agent.model
    # Imagined: state 1 at pose (0, 1); RIGHT from 0 learnt at 5 against the self-loop prior 1,
    # its reverse LEFT from 1 at 3 against 1; walls LEFT, UP, DOWN of state 0 at 10 + 1.
    assert model.num_states == 2 and model.poses == [(0, 0), (0, 1)]
    B = model.transition_tensor()
    np.testing.assert_allclose(B[:, 0, RIGHT], [1 / 6, 5 / 6])
    np.testing.assert_allclose(B[:, 1, LEFT], [3 / 4, 1 / 4])
    for wall in (LEFT, UP, DOWN):
        np.testing.assert_allclose(B[:, 0, wall], [1, 0])
    np.testing.assert_allclose(B[:, :, STAY], np.eye(2))
    assert model.B.counts[0, RIGHT].tolist()[:2] == [1.0, 5.0]
    assert action == RIGHT  # the only open move, and it gains information

    action = agent.step(observe(world, (0, 1)))
    # Posterior: prior B[:, 0, RIGHT] = (1/6, 5/6), pose (0, 1) only in state 1 -> q = (0, 1).
    np.testing.assert_array_equal(agent.belief, [0.0, 1.0])
    B = model.transition_tensor()
    np.testing.assert_allclose(B[:, 0, RIGHT], [1 / 16, 15 / 16])  # 5 imagined + 10 experienced
    np.testing.assert_allclose(B[:, 1, LEFT], [15 / 16, 1 / 16])  # 3 imagined + 7 reverse + 5 imagined link
    for wall in (RIGHT, UP, DOWN):
        np.testing.assert_allclose(B[:, 1, wall], [0, 1])
    # Colour 1 is new: outcome 1; state 0 (visited) gets no count for it, state 1 had 0.01 per colour.
    np.testing.assert_allclose(model.A_o.counts, [[1.0, 0.01], [0.0, 1.01]])
    assert action in (LEFT, STAY)


def test_one_corridor_of_three_rooms_from_the_middle():
    """1x3 corridor from the middle: both neighbours are imagined at step 0; after going left the left
    room's colour is learnt and its RIGHT link is experienced-reverse + imagined."""
    world = parse_layout("4 5 6")
    agent = NavigationAgent(IMPROVED, seed=0)
    agent.step(observe(world, (0, 1)))
    model = agent.model
    assert model.poses == [(0, 0), (0, -1), (0, 1)]
    B = model.transition_tensor()
    np.testing.assert_allclose(B[:, 0, LEFT], [1 / 6, 5 / 6, 0])
    np.testing.assert_allclose(B[:, 0, RIGHT], [1 / 6, 0, 5 / 6])
    np.testing.assert_allclose(B[:, 1, RIGHT], [3 / 4, 1 / 4, 0])
    agent.last_action = LEFT
    agent.step(observe(world, (0, 0)))
    np.testing.assert_array_equal(agent.belief, [0.0, 1.0, 0.0])
    B = model.transition_tensor()
    np.testing.assert_allclose(B[:, 0, LEFT], [1 / 16, 15 / 16, 0])
    np.testing.assert_allclose(B[:, 1, RIGHT], [15 / 16, 1 / 16, 0])
    np.testing.assert_allclose(B[:, 1, LEFT], [0, 1, 0])  # the corridor's end is a wall: 10 + 1 self-loop
    assert model.colours == [5, 4]
    np.testing.assert_allclose(model.A_o.table[:, 1], [0.01 / 1.02, 1.01 / 1.02])


@pytest.mark.parametrize("name", ["grid_3x3", "grid_t_maze_alias", "grid_donut"])
def test_the_map_ends_with_one_state_per_reachable_room(name):
    world = named_world(name)
    agent = NavigationAgent(EXPLORER, seed=1)
    cells = drive(world, world.rooms[0], agent, 60)
    assert set(cells) == set(world.rooms)
    start = world.rooms[0]
    poses = agent.map_states()
    cells_of_states = {(start[0] + p[0], start[1] + p[1]) for p in poses}
    assert cells_of_states == set(world.rooms)
    assert agent.model.num_states == world.n_rooms


def test_every_column_is_normalised_after_a_run():
    world = named_world("grid_4x4_alias")
    agent = NavigationAgent(EXPLORER, seed=2)
    drive(world, (1, 1), agent, 40)
    model = agent.model
    np.testing.assert_allclose(model.transition_tensor().sum(axis=0), 1.0, atol=1e-12)
    np.testing.assert_allclose(model.A_o.table.sum(axis=0), 1.0, atol=1e-12)
    np.testing.assert_allclose(model.pose_tensor().sum(axis=0), 1.0, atol=1e-12)


def test_states_and_colours_grow_through_the_engine():
    world = named_world("grid_3x3")
    agent = NavigationAgent(IMPROVED, seed=0)
    drive(world, (1, 1), agent, 3)
    model = agent.model
    assert model.state.num_states == model.num_states == model.A_o.table.shape[1]
    assert model.B.shape == (model.num_states, model.num_states, 5)
    assert model.colour.num_states == len(model.colours) == model.A_o.table.shape[0]


def test_bump_mode_learns_a_wall_from_a_move_that_did_not_move():
    config = replace(IMPROVED, door_sense=False)
    agent = NavigationAgent(config, seed=0)
    agent.step({"colour": 0})
    assert agent.model.num_states == 5  # all four neighbours imagined: no door sense
    agent.last_action = UP
    agent.step({"colour": 0, "moved": False})
    B = agent.model.transition_tensor()
    # UP from the start: imagined 5 to the room above, self-loop 1 + bump 10.
    up_state = agent.model.state_at((-1, 0))
    assert B[0, 0, UP] == pytest.approx(11 / 16)
    assert B[up_state, 0, UP] == pytest.approx(5 / 16)
    assert agent.pose == (0, 0)


def test_imagination_only_from_a_pose_without_a_state():
    agent = NavigationAgent(IMPROVED, seed=0)
    agent.step({"colour": 0, "doors": np.array([False, True, False, False])})
    with pytest.raises(ValueError, match="already has a state"):
        agent.model.add_state((0, 1))


def test_the_likelihood_of_a_colour_never_seen_is_its_row_once_seen():
    world = named_world("grid_3x3")
    agent = NavigationAgent(IMPROVED, seed=0)
    drive(world, (1, 1), agent, 5)
    model = agent.model
    before = model.likelihood_of_colour(99).copy()
    assert (before[model.visited] == 0).all()
    outcome = model.colour_outcome(99)
    assert np.array_equal(before, model.A_o.table[outcome])


def test_blocked_probabilities_are_the_self_loops_of_B():
    world = named_world("grid_4x4_alias")
    agent = NavigationAgent(EXPLORER, seed=1)
    drive(world, (0, 0), agent, 12)
    B = agent.model.transition_tensor()
    diagonal = np.stack([np.diagonal(B[:, :, m]) for m in (LEFT, RIGHT, UP, DOWN)], axis=1)
    np.testing.assert_array_equal(agent.model.blocked_probabilities(), diagonal)


def test_a_felt_move_leaves_out_the_self_loop_and_an_unknown_move_keeps_the_belief():
    """1x3 corridor from the middle (state 0; imagined 1 on the left, 2 on the right)."""
    world = parse_layout("4 5 6")
    agent = NavigationAgent(IMPROVED, seed=0)
    agent.step(observe(world, (0, 1)))
    model = agent.model
    np.testing.assert_allclose(model.predict_felt(np.array([1.0, 0, 0]), LEFT, True), [0, 1, 0])
    # state 1 has learnt nothing about LEFT but its prior self-loop: the belief stays.
    np.testing.assert_allclose(model.predict_felt(np.array([0, 1.0, 0]), LEFT, True), [0, 1, 0])
    np.testing.assert_allclose(model.predict_felt(np.array([0.5, 0.5, 0]), RIGHT, False), [0.5, 0.5, 0])


def test_door_evidence_worked_by_hand():
    """1x2 corridor after the first step: state 0 visited (walls LEFT, UP, DOWN at 10 + 1 self-loop, RIGHT
    imagined at 5 against 1, so blocked with probability 1/6); state 1 imagined, doors unknown."""
    world = parse_layout("0 1")
    agent = NavigationAgent(IMPROVED, seed=0)
    agent.step(observe(world, (0, 0)))
    noise = agent.config.door_noise
    read_right_open = noise + (1 - 2 * noise) * 5 / 6
    expected = [(1 - noise) ** 3 * read_right_open, 1 / 16]  # colour 0 is certain at both (one colour known)
    doors = np.array([False, True, False, False])
    np.testing.assert_allclose(evidence(agent.model, 0, doors, agent.config), expected, rtol=1e-12)
    # with the RIGHT door shut: that door now disagrees with what state 0 learnt
    shut = np.zeros(4, dtype=bool)
    np.testing.assert_allclose(evidence(agent.model, 0, shut, agent.config)[0], (1 - noise) ** 3 * (1 - read_right_open))


def test_the_localisation_posterior_is_evidence_times_prior_normalised():
    config = IMPROVED
    likelihood = np.array([0.5, 0.1, 0.02, 0.9])
    prior = np.array([0.1, 0.6, 0.2, 0.1])
    expected = likelihood * prior / (likelihood * prior).sum()
    np.testing.assert_allclose(posterior(likelihood, prior, config), expected, rtol=1e-12)
