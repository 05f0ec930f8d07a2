"""Exploration beyond the paper's worlds: the frontier rule near the oracle, the lost planner's view bounded,
the planner's view exactly as deep as its plans, and the displacement prior on the visited rooms only."""

from dataclasses import replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, oracle
from aifgraph.envs.generate import random_world
from aifgraph.envs.layout import parse_layout
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED
from aifgraph.models.navigation.localisation import displacement_prior, lost_prior, tracking_prior
from aifgraph.models.navigation.planning import ScoreTerms, capped_belief, local_view, reachable_states
from aifgraph.models.pomdp import PYMDP_LEGACY, POMDP
from aifgraph.planners import PrefixTree, corner_policies, policy_neg_efe

SIZE = 12
SEEDS = range(3)


def steps_to_visit_every_room(world, config, seed, start):
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    agent = NavigationAgent(config, seed=seed)
    visited = {start}
    steps = 0
    while len(visited) < world.n_rooms and steps < 6 * world.n_rooms:
        observation, _, _, _, info = env.step(agent.step({**observation, "moved": info["moved"]}))
        visited.add(tuple(info["pose"]))
        steps += 1
    agent.step({**observation, "moved": info["moved"]})  # the agent takes in the last room
    return steps, agent


def start_of(world, seed):
    return world.rooms[int(np.random.default_rng(seed).integers(world.n_rooms))]


def test_improved_visits_every_room_of_a_large_world_within_1_3_times_the_oracle():
    steps, best, without = [], [], []
    for seed in SEEDS:
        world = random_world(SIZE, SIZE, 16, seed=seed)
        start = start_of(world, seed)
        steps.append(steps_to_visit_every_room(world, IMPROVED, seed, start)[0])
        without.append(steps_to_visit_every_room(world, replace(IMPROVED, seek_frontier=False), seed, start)[0])
        best.append(oracle(world, start).value)
    ratios = np.array(steps) / np.array(best)
    assert ratios.max() <= 1.3, ratios
    # the policies alone leave rooms behind and come back for them
    assert np.sum(without) > 1.15 * np.sum(steps), (without, steps)


def test_the_frontier_map_has_one_state_per_room():
    world = random_world(SIZE, SIZE, 16, seed=0)
    _, agent = steps_to_visit_every_room(world, IMPROVED, 0, start_of(world, 0))
    assert agent.model.num_states == world.n_rooms
    assert agent.model.visited.sum() == world.n_rooms


def explored(world, config, steps, seed=0, start=None):
    start = world.rooms[0] if start is None else start
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    agent = NavigationAgent(config, seed=seed)
    for _ in range(steps):
        observation, _, _, _, info = env.step(agent.step({**observation, "moved": info["moved"]}))
    return agent


@pytest.mark.parametrize("limit", [1, 20, 60])
def test_capped_belief_keeps_the_most_probable_states_while_their_reach_fits(limit):
    world = random_world(8, 8, 4, seed=3)
    agent = explored(world, IMPROVED, 80)
    model = agent.model
    rng = np.random.default_rng(limit)
    belief = rng.random(model.num_states) * model.visited
    belief /= belief.sum()
    depth = 3
    capped = capped_belief(model, belief, depth, limit)
    kept = np.flatnonzero(capped)
    order = np.argsort(-belief)
    # brute force: the longest prefix of the states by decreasing belief whose reach fits (at least one)
    expected = 1
    for k in range(1, np.count_nonzero(belief) + 1):
        if reachable_states(model, order[:k], depth).size <= limit:
            expected = k
        else:
            break
    assert sorted(kept.tolist()) == sorted(order[:expected].tolist())
    np.testing.assert_allclose(capped[kept], belief[kept] / belief[kept].sum())
    if expected > 1:
        assert reachable_states(model, kept, depth).size <= limit


CORRIDOR = " ".join(str(c % 5) for c in range(14))


def test_the_planners_view_holds_every_state_a_plan_can_reach():
    """Policy scores on the local view equal those of the whole map as a dense POMDP. The belief is at one
    end of a corridor longer than the plans, so a view one step too shallow loses the rooms six moves away."""
    world = parse_layout(CORRIDOR)
    config = replace(IMPROVED, unlearnt_moves="self-loop")  # the view's B_s is then the model's own
    agent = explored(world, config, 30)
    model = agent.model
    assert model.visited.all() and model.num_states == world.n_rooms
    end = model.state_at((0, 0))
    belief = np.zeros(model.num_states)
    belief[end] = 1.0
    view, states = local_view(model, belief, config.lookahead, ScoreTerms(info_gain=True))
    policies = corner_policies(config.lookahead)
    ours = policy_neg_efe(view, belief[states], PrefixTree.from_policies(policies))
    pomdp = POMDP([model.A_o.table.copy(), model.pose_tensor()], [model.transition_tensor()],
                  conventions=PYMDP_LEGACY)
    dense = pomdp.neg_efe([belief], policies[:, :, None], use_utility=False, states_info_gain="joint")
    np.testing.assert_allclose(ours, dense, atol=1e-5)
    assert states.size == config.lookahead + 1  # a corridor: the end room and the six beyond it


def test_the_displacement_prior_is_uniform_over_the_rooms_visited_only():
    world = random_world(6, 6, 3, seed=1)
    start = world.rooms[0]
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    agent = NavigationAgent(IMPROVED, seed=1)
    poses = {(0, 0)}
    for _ in range(12):
        observation, _, _, _, info = env.step(agent.step({**observation, "moved": info["moved"]}))
        poses.add((info["pose"][0] - start[0], info["pose"][1] - start[1]))
    model = agent.model
    assert model.num_states > len(poses)  # imagined rooms beyond the visited ones
    expected = np.zeros(model.num_states)
    for pose in poses:  # the rooms the agent has been in, from its true path
        expected[model.state_at(pose)] = 1.0 / len(poses)
    np.testing.assert_allclose(displacement_prior(model), expected)
    # the priors of localisation, from the dense tables: (1 - kappa) B q A_p[pose] + kappa u, and without a
    # pose (1 - kappa) B_felt q + kappa u, u on the visited rooms only
    kappa = IMPROVED.displacement_weight
    state = int(np.argmax(agent.belief))
    previous = np.eye(model.num_states)[state]
    B = model.transition_tensor()
    for action in range(4):
        pose = model.poses[int(model.state_pose[int(np.argmax(B[:, state, action]))])]
        at_pose = np.array([model.poses[int(p)] == pose for p in model.state_pose], dtype=float)
        tracked = (1 - kappa) * B[:, :, action] @ previous * at_pose + kappa * expected
        np.testing.assert_allclose(tracking_prior(model, previous, action, pose, IMPROVED), tracked, atol=1e-12)
        column = B[:, state, action].copy()
        if (column > 0).sum() > 1:
            column[state] = 0.0
        lost = (1 - kappa) * column / column.sum() + kappa * expected
        np.testing.assert_allclose(lost_prior(model, previous, action, True, IMPROVED), lost, atol=1e-12)


@pytest.mark.parametrize("size, seed", [(4, 0), (12, 1), (12, 2)])
def test_in_the_default_config_a_kidnapping_after_exploration_is_noticed_and_the_map_survives(size, seed):
    """``IMPROVED`` as it is: once every room is visited it is carried to the room farthest from where it is;
    it notices at once, re-localises on the true room within 30 steps, and its map keeps one state per room."""
    world = random_world(size, size, 16 if size > 4 else 4, seed=seed)
    start = start_of(world, seed)
    steps, agent = steps_to_visit_every_room(world, IMPROVED, seed, start)
    step = steps + 3
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    plain = NavigationAgent(IMPROVED, seed=seed)
    for _ in range(step):  # the same run, to find where the agent is at the kidnapping
        observation, _, _, _, info = env.step(plain.step({**observation, "moved": info["moved"]}))
    here = tuple(info["pose"])
    room = max(world.rooms, key=lambda r: (abs(r[0] - here[0]) + abs(r[1] - here[1]), r))
    env = RoomsEnv(world, kidnap={"step": step, "to": room})
    observation, info = env.reset(options={"start": start})
    agent = NavigationAgent(IMPROVED, seed=seed)
    statuses, cells, poses = [], [], []
    for _ in range(step + 40):
        action = agent.step({**observation, "moved": info["moved"]})
        statuses.append(agent.status)
        cells.append(tuple(info["pose"]))
        poses.append(agent.pose)
        observation, _, _, _, info = env.step(action)
    assert cells[step] == room
    assert all(status == "tracking" for status in statuses[:step])
    assert statuses[step] != "tracking"
    back = next(t for t in range(step, len(statuses)) if statuses[t] == "relocalised")
    assert back - step <= 30
    for t in range(back, len(statuses)):
        assert poses[t] == (cells[t][0] - start[0], cells[t][1] - start[1])
    assert agent.model.num_states == world.n_rooms
