"""Each switch of ``NavigationConfig`` (``SWITCHES``) changes the rule it names and nothing else.

Every test runs ``PAPER`` and ``PAPER`` with one switch on through the same first step(s) of grid_3x3 from
(0, 0), the same actions, and compares. The worked numbers of ``PAPER`` itself are in
``test_navigation_paper_agent.py``.
"""

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from aifgraph.envs import RoomsEnv, named_world
from aifgraph.experiments.episode import run_episode
from aifgraph.models.navigation.agent import LOST, TRACKING, NavigationAgent
from aifgraph.models.navigation.config import IMPROVED, MAP_SWITCHES, PAPER, SWITCHES
from aifgraph.models.navigation.model import DOWN, LEFT, MOVES, RIGHT, STAY, UP
from aifgraph.models.navigation.persistence import load_map, save_map

WORLD = named_world("grid_3x3")


def after(config, actions, world=WORLD, start=(0, 0)):
    """The agent after the observations along ``actions`` (the step after the last action included)."""
    agent = NavigationAgent(config, seed=0)
    cell = start
    for action in actions:
        agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)})
        agent.replace_action(action)
        cell = world.move(cell, action)
    agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)})
    return agent


def learnt(model):
    """Dense learnt counts of the four moves, ``(n, n, 4)`` (no prior)."""
    n = model.num_states
    return model.B.dense_block(np.arange(n), np.arange(n), list(MOVES), counts=True)


def with_switch(name):
    return replace(PAPER, **{name: getattr(IMPROVED, name)})


def test_every_switch_is_off_in_paper_and_on_in_improved():
    for name in SWITCHES:
        assert getattr(PAPER, name) != getattr(IMPROVED, name), name
    assert replace(PAPER, **{name: getattr(IMPROVED, name) for name in SWITCHES}) == IMPROVED


def test_imagine_known_links_adds_only_the_imagined_move_to_a_known_pose():
    """At (0, 1) after RIGHT, LEFT leads to (0, 0), which has a state: only the switch imagines it, one count
    of ``lr_imagined`` on that entry, and nothing else differs."""
    paper, switched = after(PAPER, [RIGHT]).model, after(with_switch("imagine_known_links"), [RIGHT]).model
    difference = learnt(switched) - learnt(paper)
    source, target = switched.state_at((0, 1)), switched.state_at((0, 0))
    expected = np.zeros_like(difference)
    expected[target, source, LEFT] = PAPER.lr_imagined
    np.testing.assert_allclose(difference, expected, atol=1e-12)
    np.testing.assert_array_equal(switched.colour_table(), paper.colour_table())
    np.testing.assert_array_equal(switched.pose_tensor(), paper.pose_tensor())


def test_sparse_transitions_drop_the_uniform_prior_and_imagine_onto_the_new_state_alone():
    paper, switched = after(PAPER, [RIGHT]).model, after(with_switch("sparse_transitions"), [RIGHT]).model
    B_paper, B_sparse = paper.transition_tensor(), switched.transition_tensor()
    assert (B_paper[:, :, list(MOVES)] > 0).all()
    ghost, source = switched.state_at((1, 1)), switched.state_at((0, 1))
    column = B_sparse[:, ghost, LEFT]  # nothing learnt or imagined of LEFT from (1, 1)
    assert column[ghost] == 1.0 and column.sum() == 1.0  # only its self-loop prior
    assert learnt(switched)[ghost, source, DOWN] == PAPER.lr_imagined
    np.testing.assert_array_equal(switched.colour_table(), paper.colour_table())
    np.testing.assert_array_equal(switched.pose_tensor(), paper.pose_tensor())


def test_accumulate_colour_counts_changes_how_a_o_is_learnt():
    """After RIGHT: colours in order of first sight, counts that accumulate (state 1 saw colour 1 once with
    certainty: ``colour_prior`` + ``lr_observation``; its colour column started at ``colour_prior``, not
    uniform over colour values). ``A_p`` is learnt as before; ``B`` differs only through the beliefs, which
    read ``A_o`` (the start belief is ``[2/3, 1/3]`` instead of ``[0.8, 0.2]``)."""
    config = with_switch("accumulate_colour_counts")
    paper, switched = after(PAPER, [RIGHT]), after(config, [RIGHT])
    model = switched.model
    assert model.colours == [0, 1] and paper.model.colours == [0, 1]
    np.testing.assert_allclose(model.A_o.counts[:, 1], [config.colour_prior, config.colour_prior + 1.0], atol=1e-12)
    np.testing.assert_allclose(model.A_o.counts[:, 0], [config.lr_observation, 0.0], atol=1e-12)
    np.testing.assert_allclose(paper.model.A_o.counts[:, :2], [[1, 1 / 6], [0, 5 / 6]], atol=1e-12)
    start = NavigationAgent(config, seed=0)
    start.step({"colour": WORLD.colour((0, 0)), "doors": WORLD.open_moves((0, 0))})
    np.testing.assert_allclose(start.belief, [2 / 3, 1 / 3])
    np.testing.assert_allclose(model.pose_tensor(), paper.model.pose_tensor(), atol=1e-12)


def test_certain_pose_keeps_a_p_certain_and_imagines_onto_the_new_state():
    paper, switched = after(PAPER, [RIGHT, DOWN]).model, after(with_switch("certain_pose"), [RIGHT, DOWN]).model
    A_p = switched.pose_tensor()
    assert set(np.unique(A_p)) == {0.0, 1.0} and (A_p.sum(axis=0) == 1).all()
    assert not set(np.unique(paper.pose_tensor())) <= {0.0, 1.0}
    source, ghost = switched.state_at((0, 1)), switched.state_at((0, 2))
    assert learnt(switched)[:, source, RIGHT][ghost] == PAPER.lr_imagined
    assert learnt(paper)[:, source, RIGHT][ghost] < PAPER.lr_imagined


def test_imagine_at_start_learns_the_start_room_at_the_first_observation():
    start = {"colour": WORLD.colour((0, 0)), "doors": WORLD.open_moves((0, 0))}
    paper = NavigationAgent(PAPER, seed=0)
    paper.step(start)
    switched = NavigationAgent(with_switch("imagine_at_start"), seed=0)
    switched.step(start)
    assert paper.model.num_states == 2 and not learnt(paper.model).any()
    model = switched.model
    assert model.num_states == 3 and model.poses == [(0, 0), (0, 1), (1, 0)]
    for wall in (LEFT, UP):  # the wall, plus the share of the imagined reverse moves on the start state
        assert PAPER.lr_wall <= learnt(model)[0, 0, wall] < PAPER.lr_wall + PAPER.lr_imagined_reverse


def test_kidnap_detection_stops_learning_when_the_observation_contradicts_the_pose():
    """After RIGHT, DOWN, LEFT the agent is at (1, 0); it moves RIGHT, back to the visited (1, 1) (colour 4,
    all doors open), but is shown the start room (0, 0) (colour 0, doors RIGHT and DOWN). Without detection
    the authors' agent takes it for (1, 1) and learns colour 0 there; with it, the agent is lost and learns
    nothing."""
    observation = {"colour": WORLD.colour((0, 0)), "doors": WORLD.open_moves((0, 0))}
    outcomes = {}
    for config in (PAPER, with_switch("kidnap_detection")):
        agent = after(config, [RIGHT, DOWN, LEFT])
        agent.replace_action(RIGHT)
        counts = agent.model.A_o.counts.copy()
        agent.step(observation)
        outcomes[config.kidnap_detection] = (agent.status, counts, agent.model)
    status, counts, model = outcomes[False]
    centre = model.state_at((1, 1))
    assert status == TRACKING and model.colour_table()[0, centre] > counts[0, centre] + 0.5
    status, counts, model = outcomes[True]
    assert status == LOST
    np.testing.assert_array_equal(model.A_o.counts[:counts.shape[0], :counts.shape[1]], counts)


def test_support_floor_drops_only_the_negligible_tail_of_the_belief():
    paper, switched = after(PAPER, [RIGHT]), after(with_switch("support_floor"), [RIGHT])
    tail = (paper.belief > 0) & (paper.belief < 1e-9)
    assert tail.any()
    assert (switched.belief[tail] == 0).all()
    np.testing.assert_allclose(switched.belief, np.where(tail, 0.0, paper.belief), atol=1e-15)


def test_mmp_shared_window_replaces_the_per_policy_solution_and_changes_nothing_at_fixed_point():
    mmp = replace(PAPER, inference="mmp")
    per_policy, shared = after(mmp, [RIGHT, DOWN]), after(replace(mmp, mmp_shared_window=True), [RIGHT, DOWN])
    assert per_policy.policy_free_energy is not None and per_policy.policy_free_energy.shape == (145,)
    assert shared.policy_free_energy is None
    assert not np.allclose(per_policy.belief, shared.belief)
    fixed, fixed_switched = after(PAPER, [RIGHT, DOWN]), after(with_switch("mmp_shared_window"), [RIGHT, DOWN])
    np.testing.assert_array_equal(fixed.belief, fixed_switched.belief)
    np.testing.assert_array_equal(fixed.model.transition_tensor(), fixed_switched.model.transition_tensor())


def test_goal_preference_is_the_goal_colours_log_preference_and_only_that():
    for config in (PAPER, with_switch("goal_preference")):
        agent = NavigationAgent(replace(config, goal_colour=1), seed=0)
        agent.step({"colour": WORLD.colour((0, 1)), "doors": WORLD.open_moves((0, 1))})
        preferences = agent.score_terms().preferences
        goal = agent.model.colours.index(1)
        assert preferences[goal] == config.goal_preference
        assert (np.delete(preferences, goal) == 0).all()
    assert PAPER.goal_preference == 1.0  # the authors' one-hot C


def _goal_run(config, model, world, start, steps):
    """Goal mode on ``model`` (a learnt map, read with its own map switches), the agent lost at ``start``:
    the actions it took and whether it is done."""
    config = replace(config, **{name: getattr(model.config, name) for name in MAP_SWITCHES})
    agent = NavigationAgent(config, seed=1, model=model)
    trace = run_episode(RoomsEnv(world), agent, max_steps=steps, seed=1, start=start, score_structure=False)
    return trace.actions, agent.done


def test_settle_on_goal_stays_in_the_goal_room_the_papers_rules_walk_out_of():
    """grid_3x3_alias, red goal, lost at (1, 1) on a learnt map: (1, 1) is red and so are (0, 1) and (0, 0).
    The authors' agent walks on for the 30 steps (it re-localises, then moves between red rooms); with the
    switch it stays at once."""
    world = named_world("grid_3x3_alias")
    explorer = NavigationAgent(IMPROVED, seed=0)
    assert run_episode(RoomsEnv(world), explorer, max_steps=60, start=(0, 0)).success
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "map.npz"
        save_map(path, explorer.model)
        paper = _goal_run(replace(PAPER, goal_colour=0), load_map(path)[0], world, (1, 1), 30)
        switched = _goal_run(replace(with_switch("settle_on_goal"), goal_colour=0), load_map(path)[0], world,
                             (1, 1), 30)
    assert not paper[1] and len(paper[0]) == 31 and STAY not in paper[0]
    assert switched == ([STAY], True)


def test_settle_on_goal_changes_neither_exploration_nor_a_step_away_from_the_goal_colour():
    for goal in (None, 3):  # (0, 0) is colour 0: exploring, and seeking colour 3 from there
        plain = after(replace(PAPER, goal_colour=goal), [RIGHT, DOWN])
        switched = after(replace(with_switch("settle_on_goal"), goal_colour=goal), [RIGHT, DOWN])
        assert plain.last_plan.num_policies == switched.last_plan.num_policies == 145
        np.testing.assert_array_equal(plain.last_plan.action_probabilities, switched.last_plan.action_probabilities)
        assert not switched.done


def test_goal_search_seeks_the_nearest_unvisited_room_while_no_goal_room_is_known():
    goal = WORLD.colour((2, 2))  # not seen on the way (0, 0), (0, 1), (1, 1)
    searching = after(replace(with_switch("goal_search"), goal_colour=goal), [RIGHT, DOWN])
    assert searching.last_plan.num_policies == 0 and searching.last_plan.path is not None
    assert not searching.model.visited[searching.last_plan.path.states[-1]]
    assert searching.last_plan.path.actions.size == 1  # an unvisited neighbour is one move away
    plain = after(replace(PAPER, goal_colour=goal), [RIGHT, DOWN])
    assert plain.last_plan.num_policies == 145 and plain.last_plan.path is None


def test_goal_search_leaves_the_step_to_the_policies_once_a_goal_room_is_known():
    goal = WORLD.colour((0, 0))  # the start room, two moves behind the agent at (1, 1)
    searching = after(replace(with_switch("goal_search"), goal_colour=goal), [RIGHT, DOWN])
    assert searching.goal_states().size == 1
    assert searching.last_plan.num_policies == 145
