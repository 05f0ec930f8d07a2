"""The Viterbi planner driving agents: the CSCG baselines' navigation, and our agent to a goal colour or to the
frontier."""

from dataclasses import replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, named_world
from aifgraph.experiments.agents import goal_distance
from aifgraph.experiments.episode import run_episode
from aifgraph.experiments.cscg_baseline import BaselineConfig
from aifgraph.experiments.cscg_baseline import run_episode as run_cscg_episode
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED as PAPER
from aifgraph.models.navigation.model import MOVES, PoseStateModel, STAY
from aifgraph.models.navigation.planning import graph_view

WORLD = named_world("grid_3x3")
COLOURS = sorted(set(WORLD.colours[WORLD.colours >= 0].tolist()))
VITERBI = replace(PAPER, planner="viterbi")
MAP_ORIGIN = (0, 0)
"""The room the learnt map was explored from: its pose (0, 0)."""

BRIDGE_ERA_ACTIONS = {
    # recorded with the CSCG's own bridge code (models/cscg/planning.py before the planner existed), first 60
    # moves; both episodes break exact ties with the agent's generator about 20 times
    ("grid_3x3_alias", "colour", 0): [3, 2, 2, 1, 1, 0, 0, 3, 0, 0, 2, 2, 0, 2, 2, 3, 1, 3, 3, 3, 3, 2, 1, 2, 3, 1, 3,
                                      1, 1, 1, 2, 2, 2, 0, 2, 3, 1, 0, 2, 3, 0, 0, 3, 0, 0, 1, 0, 2, 1, 2, 2, 2, 2, 2,
                                      2, 1, 2, 1, 1, 1],
    ("grid_3x3", "pose", 1): [1, 2, 3, 3, 0, 0, 1, 2, 2, 2, 2, 0, 3, 3, 0, 2, 0, 2, 1, 1, 0, 3, 1, 1, 0, 3, 1, 2, 1, 2,
                              3, 1, 3, 3, 3, 0, 3, 1, 3, 2, 2, 2, 1, 3, 2, 1, 2, 2, 3, 0, 0, 2, 2, 0, 1, 3, 2, 3, 2, 3],
}


@pytest.mark.parametrize("world, observation, seed", list(BRIDGE_ERA_ACTIONS))
def test_the_cscg_navigates_exactly_as_with_its_former_bridge(world, observation, seed):
    config = BaselineConfig(observation=observation, policy="navigate")
    episode = run_cscg_episode(named_world(world), config, seed=seed, step_limit=60)
    assert episode.actions.tolist() == BRIDGE_ERA_ACTIONS[(world, observation, seed)]


def explored_map(seed=0):
    """The map our agent learns of grid_3x3 exploring with the Viterbi planner from :data:`MAP_ORIGIN`."""
    agent = NavigationAgent(VITERBI, seed=seed)
    trace = run_episode(RoomsEnv(WORLD), agent, max_steps=60, start=MAP_ORIGIN)
    assert trace.success
    return agent.model.to_arrays()


def test_exploring_with_viterbi_learns_the_structure_of_grid_3x3():
    agent = NavigationAgent(VITERBI, seed=0)
    trace = run_episode(RoomsEnv(WORLD), agent, max_steps=60, start=(1, 1))
    assert trace.success and trace.steps_structure <= 2 * WORLD.n_rooms


def test_exploring_with_viterbi_and_no_door_sense_learns_the_structure_by_bumping():
    """A wall learnt by bumping must outweigh the room imagined behind it; else the agent bumps forever."""
    world = named_world("grid_3x3")
    agent = NavigationAgent(replace(PAPER, planner="viterbi", door_sense=False), seed=0)
    trace = run_episode(RoomsEnv(world, door_sense=False), agent, max_steps=100, start=(0, 0))
    assert trace.steps_structure is not None


@pytest.mark.parametrize("colour", COLOURS)
def test_from_scratch_the_agent_reaches_and_stays_in_a_room_of_the_goal_colour(colour):
    agent = NavigationAgent(replace(VITERBI, goal_colour=colour), seed=0)
    trace = run_episode(RoomsEnv(WORLD), agent, max_steps=60, start=(1, 1), score_structure=False)
    assert agent.done and trace.colours[-1] == colour and trace.actions[-1] == STAY


@pytest.mark.parametrize("colour", COLOURS)
def test_on_a_learnt_map_at_a_known_pose_the_agent_takes_a_shortest_path(colour):
    arrays = explored_map()
    start = (2, 2)
    config = replace(VITERBI, goal_colour=colour)
    model = PoseStateModel.from_arrays(config, arrays)
    agent = NavigationAgent(config, seed=0, model=model, pose=(start[0] - MAP_ORIGIN[0], start[1] - MAP_ORIGIN[1]))
    trace = run_episode(RoomsEnv(WORLD), agent, max_steps=30, start=start, score_structure=False)
    assert agent.done and trace.colours[-1] == colour
    assert len(trace.actions) - 1 == goal_distance(WORLD, start, colour)


@pytest.mark.parametrize("colour", COLOURS[::3])
def test_on_a_learnt_map_starting_lost_the_agent_relocalises_and_reaches_the_goal(colour):
    config = replace(VITERBI, goal_colour=colour)
    agent = NavigationAgent(config, seed=0, model=PoseStateModel.from_arrays(config, explored_map()))
    trace = run_episode(RoomsEnv(WORLD), agent, max_steps=40, start=(2, 0), score_structure=False)
    assert agent.done and trace.colours[-1] == colour


def test_in_a_goal_room_the_first_action_is_stay():
    colour = WORLD.colour((1, 1))
    agent = NavigationAgent(replace(VITERBI, goal_colour=colour), seed=0)
    assert agent.step({"colour": colour, "doors": np.ones(4, dtype=int)}) == STAY and agent.done


def test_the_first_move_is_always_an_open_one():
    agent = NavigationAgent(VITERBI, seed=0)
    doors = np.array([0, 1, 0, 0])
    assert agent.step({"colour": 0, "doors": doors}) == MOVES[1]


def test_without_the_goal_colour_in_view_the_targets_are_the_unvisited_states():
    agent = NavigationAgent(replace(VITERBI, goal_colour=7), seed=0)
    agent.step({"colour": 0, "doors": np.array([0, 1, 0, 1])})
    model = agent.model
    assert agent.path_targets().tolist() == np.flatnonzero(~model.visited).tolist() != []


def test_the_learnt_graph_has_an_imagined_move_certain_and_no_successor_where_only_the_prior_is():
    agent = NavigationAgent(VITERBI, seed=0)
    agent.step({"colour": 0, "doors": np.array([0, 1, 0, 0])})  # one imagined neighbour, to the RIGHT
    model = agent.model
    view, states = graph_view(model, np.eye(model.num_states)[0], 5, np.array([1]))
    learnt, full = view.transition_graph(True), view.transition_graph(False)
    right, left = MOVES[1], MOVES[0]
    assert learnt[right, 0, 1] == 1.0 and 0 < full[right, 0, 1] < 1.0  # the prior's self-loop is left out
    assert learnt[left, 1].sum() == 1.0 and learnt[right, 1].sum() == 0.0  # back: imagined; onward: nothing
    np.testing.assert_array_equal(learnt[STAY], np.eye(states.size))
