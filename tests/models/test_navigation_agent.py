"""The navigation agent as a whole: runs are reproducible from the seed, and goal mode reaches the goal and stops."""

from dataclasses import replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, named_world, parse_layout
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import EXPLORER, IMPROVED, PAPER
from aifgraph.models.navigation.model import LEFT, RIGHT, STAY


def record_run(world, config, seed, start, steps):
    """Run the agent ``steps`` steps in ``world``; returns its actions, its belief at every step, and the agent."""
    env = RoomsEnv(world)
    agent = NavigationAgent(config, seed=seed)
    observation, info = env.reset(options={"start": start})
    actions, beliefs = [], []
    for _ in range(steps):
        action = agent.step({**observation, "moved": info["moved"]})
        actions.append(action)
        beliefs.append(agent.belief.copy())
        observation, _, _, _, info = env.step(action)
    return actions, beliefs, agent


@pytest.mark.parametrize("config", [PAPER, replace(EXPLORER, planner="tree"), replace(PAPER, inference="mmp")],
                         ids=["paper", "explorer-tree", "paper-mmp"])
def test_the_same_seed_gives_the_same_run_bit_for_bit(config):
    world = named_world("grid_4x4_alias")
    first = record_run(world, config, seed=7, start=(1, 2), steps=30)
    second = record_run(world, config, seed=7, start=(1, 2), steps=30)
    assert first[0] == second[0]
    for a, b in zip(first[1], second[1]):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    maps = first[2].model.to_arrays(), second[2].model.to_arrays()
    for name in maps[0]:
        assert np.array_equal(maps[0][name], maps[1][name]), name
    assert np.array_equal(first[2].model.B.probs, second[2].model.B.probs)


def test_the_seed_is_what_varies_the_actions():
    """Exploration samples its actions (alpha = 1 here so that the draws matter): other seeds, other runs."""
    world = named_world("grid_3x3")
    config = replace(EXPLORER, alpha=1.0)
    runs = {tuple(record_run(world, config, seed=s, start=(1, 1), steps=12)[0]) for s in range(4)}
    assert len(runs) > 1


def goal_run(world, config, seed, start, max_steps):
    env = RoomsEnv(world)
    agent = NavigationAgent(config, seed=seed)
    observation, info = env.reset(options={"start": start})
    cells, actions = [info["pose"]], []
    for _ in range(max_steps):
        action = agent.step({**observation, "moved": info["moved"]})
        actions.append(action)
        if agent.done:
            break
        observation, _, _, _, info = env.step(action)
        cells.append(info["pose"])
    return agent, cells, actions


@pytest.mark.parametrize("seed", range(5))
def test_goal_mode_reaches_the_goal_colour_and_stops_there(seed):
    """From scratch in a corridor ``0 1 2``: the goal colour is not known at first, so the agent wanders
    until it sees it, then stays; it is done the first time it chooses STAY in the goal room."""
    world = parse_layout("0 1 2")
    agent, cells, actions = goal_run(world, replace(PAPER, goal_colour=2), seed, (0, 0), max_steps=40)
    assert agent.done
    assert world.colour(cells[-1]) == 2
    assert actions[-1] == STAY
    assert all(a != STAY or world.colour(c) != 2 for a, c in zip(actions[:-1], cells[:-1]))


def test_goal_mode_scores_utility_only():
    agent = NavigationAgent(replace(EXPLORER, goal_colour=5, goal_preference=3.0), seed=0)
    agent.step({"colour": 5, "doors": np.array([0, 1, 0, 0])})
    terms = agent.score_terms()
    assert not terms.info_gain and not terms.novelty
    np.testing.assert_array_equal(terms.preferences, [3.0])


def test_a_stay_in_a_room_of_another_colour_is_not_done():
    agent = NavigationAgent(replace(PAPER, goal_colour=9), seed=0)
    action = agent.step({"colour": 1, "doors": np.zeros(4)})
    assert action == STAY and not agent.done  # no open move: STAY is the only choice


def test_a_pose_without_a_map_is_refused():
    with pytest.raises(ValueError, match="only given with a model"):
        NavigationAgent(PAPER, seed=0, pose=(0, 0))


def test_a_start_pose_with_no_state_in_the_map_is_refused():
    agent = NavigationAgent(PAPER, seed=0)
    agent.step({"colour": 0, "doors": np.array([0, 1, 0, 0])})
    with pytest.raises(ValueError, match="has no state"):
        NavigationAgent(PAPER, seed=0, model=agent.model, pose=(5, 5))


def test_move_costs_choose_between_equally_near_unvisited_rooms_and_bad_ones_are_refused():
    """``IMPROVED`` in a first room with doors LEFT and RIGHT: its frontier rule draws between the two rooms
    imagined behind them, unless told what each move costs."""
    doors = {"colour": 0, "doors": np.array([1, 1, 0, 0])}
    drawn = {NavigationAgent(IMPROVED, seed=s).step(doors) for s in range(20)}
    assert drawn == {LEFT, RIGHT}
    for costs, cheapest in (([1, 6, np.inf, np.inf], LEFT), ([6, 1, np.inf, np.inf], RIGHT)):
        assert {NavigationAgent(IMPROVED, seed=s).step(doors, costs) for s in range(20)} == {cheapest}
    for bad in ([1, 2, 3], [1, np.nan, 0, 0], [1, -2, 0, 0]):
        with pytest.raises(ValueError, match="move_costs"):
            NavigationAgent(IMPROVED, seed=0).step(doors, bad)
