"""The episode runner: it records what each step was, and its scores are `experiments.scoring` on that record."""

from dataclasses import replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, Uncertainty, named_world
from aifgraph.experiments.episode import cell_to_state, run_episode
from aifgraph.experiments.scoring import first_step_all_visited, structure_learned
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import EXPLORER, IMPROVED, PAPER
from aifgraph.models.navigation.model import STAY


class Recorder(NavigationAgent):
    """The navigation agent, keeping its own view of every step to check the trace against."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.seen = []

    def step(self, observation):
        action = super().step(observation)
        self.seen.append({
            "observation": dict(observation),
            "entropy": self.belief_entropy(),
            "num_states": self.model.num_states,
            "first_action_neg_efe": self.last_plan.first_action_neg_efe.copy(),
            "B": self.model.transition_tensor(),
            "map": self.map_states(),
            "status": self.status,
        })
        return action


@pytest.fixture(scope="module")
def episode():
    world = named_world("grid_4x4_alias")
    # the policies plan every step (seek_frontier off), so that every step has first-action scores
    agent = Recorder(replace(EXPLORER, seek_frontier=False), seed=4)
    start = (2, 1)
    trace = run_episode(RoomsEnv(world), agent, max_steps=100, start=start, stop_when_learned=False)
    return world, start, agent, trace


def test_one_record_per_step_of_each_kind(episode):
    _, _, agent, trace = episode
    lengths = {len(trace.poses), len(trace.colours), len(trace.actions), len(trace.belief_entropy),
               len(trace.map_size), len(trace.first_action_neg_efe), len(trace.step_seconds), len(trace.status)}
    assert lengths == {101} and len(agent.seen) == 101


def test_the_poses_are_the_true_rooms_the_actions_lead_to(episode):
    world, start, _, trace = episode
    cell = start
    for t, action in enumerate(trace.actions):
        assert trace.poses[t] == cell
        assert trace.colours[t] == world.colour(cell)
        cell = world.move(cell, action)


def test_the_agent_got_the_observation_of_the_recorded_room(episode):
    world, _, agent, trace = episode
    for t, seen in enumerate(agent.seen):
        assert seen["observation"]["colour"] == trace.colours[t]
        np.testing.assert_array_equal(seen["observation"]["doors"], world.open_moves(trace.poses[t]))
        assert seen["observation"]["moved"] == (t > 0 and trace.poses[t] != trace.poses[t - 1])


def test_entropy_map_size_status_and_first_action_scores_are_the_agents_own(episode):
    _, _, agent, trace = episode
    for t, seen in enumerate(agent.seen):
        assert trace.belief_entropy[t] == seen["entropy"]
        assert trace.map_size[t] == seen["num_states"]
        assert trace.status[t] == seen["status"]
        np.testing.assert_array_equal(trace.first_action_neg_efe[t], seen["first_action_neg_efe"])
    assert all(np.isfinite(v).sum() >= 1 for v in trace.first_action_neg_efe)


def test_steps_discovery_and_steps_structure_are_the_scoring_of_the_trace(episode):
    world, start, agent, trace = episode
    cells = np.array([world.index(p) for p in trace.poses])
    assert trace.steps_discovery == first_step_all_visited(cells, world.n_rooms)
    learned = []
    for seen in agent.seen:
        mapping = np.full(world.n_rooms, -1)
        for i, (row, col) in enumerate(world.rooms):
            mapping[i] = seen["map"].get((row - start[0], col - start[1]), -1)
        learned.append(structure_learned(seen["B"], mapping, world.successors))
    # the structure counts once every room has been visited
    assert trace.steps_structure == next(t for t in range(trace.steps_discovery, len(learned)) if learned[t])


def test_the_episode_stops_at_the_step_the_structure_is_learned():
    world = named_world("grid_3x3")
    trace = run_episode(RoomsEnv(world), NavigationAgent(EXPLORER, seed=0), max_steps=100, start=(0, 0))
    assert trace.success and len(trace.actions) == trace.steps_structure + 1


def test_a_run_out_of_steps_is_a_failure_with_its_full_record():
    world = named_world("grid_4x4")
    trace = run_episode(RoomsEnv(world), NavigationAgent(PAPER, seed=0), max_steps=5, start=(0, 0))
    assert not trace.success and trace.steps_discovery is None and len(trace.actions) == 6
    assert trace.summary()["success"] is False and trace.summary()["steps"] == 6


def test_a_goal_agent_stops_at_its_first_stay_in_a_goal_room():
    world = named_world("grid_3x3")
    goal = world.colour((2, 2))
    agent = NavigationAgent(replace(EXPLORER, goal_colour=goal), seed=0)
    trace = run_episode(RoomsEnv(world), agent, max_steps=80, start=(0, 0), score_structure=False)
    assert agent.done
    assert trace.actions[-1] == STAY and trace.colours[-1] == goal
    assert not any(a == STAY and c == goal for a, c in zip(trace.actions[:-1], trace.colours[:-1]))


def test_a_kidnapping_shows_in_the_true_poses():
    world = named_world("grid_3x3")
    env = RoomsEnv(world, kidnap={"step": 3, "to": (2, 2)})
    trace = run_episode(env, NavigationAgent(EXPLORER, seed=0), max_steps=3, start=(0, 0))
    assert trace.poses[3] == (2, 2) and trace.poses[2] != (2, 2)


def test_cell_to_state_maps_each_room_through_the_agents_poses(episode):
    world, start, agent, _ = episode
    mapping = cell_to_state(agent, world, start)
    poses = agent.map_states()
    for i, (row, col) in enumerate(world.rooms):
        assert mapping[i] == poses[(row - start[0], col - start[1])]


@pytest.mark.parametrize("max_steps", [-1, 2.5, True])
def test_a_bad_step_limit_is_refused(max_steps):
    with pytest.raises(ValueError, match="max_steps"):
        run_episode(RoomsEnv(named_world("grid_3x3")), NavigationAgent(seed=0), max_steps=max_steps)


def test_when_a_door_closes_the_episode_runs_on_until_the_changed_structure_is_learned():
    """grid_3x3 from (0, 0): our agent learns the structure by step 8; the door between (1, 1) and (1, 2)
    closes at step 20, so the episode goes on until the map holds the wall, and says how long that took."""
    world = named_world("grid_3x3")
    changes = [{"step": 20, "close": ((1, 1), (1, 2))}]
    env = RoomsEnv(world, uncertainty=Uncertainty(changes=changes))
    agent = NavigationAgent(IMPROVED, seed=0)
    trace = run_episode(env, agent, max_steps=300, start=(0, 0))
    assert trace.steps_structure is not None and trace.steps_structure < 20
    assert trace.steps_relearned is not None and len(trace.actions) - 1 == 20 + trace.steps_relearned
    changed = env.unwrapped.world
    mapping = cell_to_state(agent, changed, (0, 0))
    assert structure_learned(agent.model.transition_tensor(), mapping, changed.successors)
    assert not structure_learned(agent.model.transition_tensor(), mapping, world.successors)
    summary = trace.summary()
    assert summary["steps_relearned"] == trace.steps_relearned and summary["false_edges"] == 0


def test_a_noisy_episode_counts_its_map_errors_and_a_clean_one_has_none():
    world = named_world("grid_3x3")
    clean = run_episode(RoomsEnv(world), NavigationAgent(IMPROVED, seed=0), max_steps=100, start=(0, 0)).summary()
    assert clean["rooms_mapped_twice"] == 0 and clean["false_edges"] == 0 and clean["steps_lost"] == 0
    noisy = run_episode(RoomsEnv(world, uncertainty=Uncertainty(slip=0.2)), NavigationAgent(IMPROVED, seed=0),
                        max_steps=100, start=(0, 0), seed=1).summary()
    assert noisy["rooms_mapped_twice"] > 0 or noisy["false_edges"] > 0


def test_a_noisy_run_can_learn_the_structure_by_the_papers_criterion_with_a_map_that_is_not_clean():
    """grid_3x3_alias at slip 0.2 and colour noise 0.1, IMPROVED (which does not track its pose under noise),
    seed 1 from (0, 0): the paper's criterion holds at step 105 on the states of the rooms' poses, while the
    map also holds second states for 3 rooms and 19 false edges. ``success_clean`` says no."""
    world = named_world("grid_3x3_alias")
    env = RoomsEnv(world, uncertainty=Uncertainty(slip=0.2, colour_noise=0.1))
    trace = run_episode(env, NavigationAgent(IMPROVED, seed=1), max_steps=400, start=(0, 0), seed=1)
    assert trace.success and trace.steps_structure == 105
    assert trace.map_errors["rooms_mapped_twice"] == 3 and trace.map_errors["false_edges"] == 19
    assert trace.clean_map is False and trace.success_clean is False
    summary = trace.summary()
    assert summary["success"] is True and summary["clean_map"] is False and summary["success_clean"] is False


@pytest.mark.parametrize("config", [IMPROVED, PAPER], ids=["IMPROVED", "PAPER"])
def test_a_noiseless_run_that_learns_the_structure_has_a_clean_map(config):
    world = named_world("grid_3x3_alias")
    trace = run_episode(RoomsEnv(world), NavigationAgent(config, seed=1), max_steps=400, start=(0, 0))
    assert trace.success and trace.clean_map is True and trace.success_clean is True
    assert trace.map_errors == {"rooms_mapped_twice": 0, "false_edges": 0, "states_placed": world.n_rooms}


def test_a_run_whose_map_is_not_scored_has_no_clean_criterion():
    trace = run_episode(RoomsEnv(named_world("grid_3x3")), NavigationAgent(IMPROVED, seed=0), max_steps=5,
                        start=(0, 0), score_structure=False)
    assert trace.map_errors is None and trace.clean_map is None and trace.success_clean is None
