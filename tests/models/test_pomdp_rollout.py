"""models.pomdp.rollout: the loop of an Agent in a gymnasium environment and what it records.

pymdp's own rollout beside it is in tests/reference/test_pymdp_envs.py.
"""

import gymnasium as gym
import numpy as np
import pytest

from aifgraph.envs import GridWorld, TMaze
from aifgraph.models.pomdp import Agent, rollout

STEPS = 7


@pytest.fixture()
def tmaze_record():
    env = TMaze(reward_probability=0.9)
    agent = Agent.like_pymdp_jax(**env.tables(), policy_len=3)
    return agent, env, rollout(agent, env, STEPS, seed=4)


def test_the_record_has_one_row_per_step(tmaze_record):
    _, env, record = tmaze_record
    assert len(record) == STEPS
    assert record.observations.shape == (STEPS, 3) and record.actions.shape == (STEPS, 2)
    assert [q.shape for q in record.qs] == [(STEPS, 5), (STEPS, 2)]
    assert record.q_pi.shape == record.neg_efe.shape == (STEPS, 5 ** 3)
    assert record.rewards.shape == (STEPS,) and len(record.infos) == STEPS
    assert not record.terminated and not record.truncated


def test_the_record_is_the_agents_step_by_step(tmaze_record):
    # Fed the recorded observations, a fresh agent's step gives the recorded actions, beliefs and q(pi).
    _, env, record = tmaze_record
    agent = Agent.like_pymdp_jax(**env.tables(), policy_len=3)
    for t in range(STEPS):
        np.testing.assert_array_equal(agent.step(record.observations[t].tolist()), record.actions[t])
        for f in range(2):
            np.testing.assert_array_equal(agent.qs[f], record.qs[f][t])
        np.testing.assert_array_equal(agent.q_pi, record.q_pi[t])


def test_each_observation_follows_the_previous_action(tmaze_record):
    _, env, record = tmaze_record
    for t in range(1, STEPS):
        before, action = record.infos[t - 1]["state"][0], record.actions[t - 1, 0]
        expected = action if (before, action) in TMaze.ADJACENT else before
        assert record.infos[t]["state"][0] == expected == record.observations[t, 0]


def test_the_same_seed_gives_the_same_record(tmaze_record):
    agent, env, record = tmaze_record
    again = rollout(agent, env, STEPS, seed=4)  # the agent is reset by rollout
    np.testing.assert_array_equal(again.observations, record.observations)
    np.testing.assert_array_equal(again.actions, record.actions)


def test_a_truncating_environment_ends_the_loop_early():
    env = gym.wrappers.TimeLimit(GridWorld(initial_position=0), max_episode_steps=3)
    agent = Agent.like_pymdp_jax(**env.unwrapped.tables())
    record = rollout(agent, env, 10, seed=0)
    assert len(record) == 3 and record.truncated and not record.terminated


def test_an_agent_with_a_planner_records_no_policy_posterior():
    from aifgraph.planners import TreeSearchPlanner

    env = GridWorld(initial_position=0)
    agent = Agent.like_pymdp_jax(**env.tables(), planner=TreeSearchPlanner(depth=1), rng=0)
    record = rollout(agent, env, 3, seed=0)
    assert record.q_pi is None and record.neg_efe is None and record.actions.shape == (3, 1)


@pytest.mark.parametrize("steps", [0, -1, 2.0, True, None])
def test_steps_must_be_a_positive_int(steps):
    env = GridWorld()
    with pytest.raises(ValueError, match="steps must be an int >= 1"):
        rollout(Agent.like_pymdp_jax(**env.tables()), env, steps)


def test_the_agent_must_be_an_agent():
    with pytest.raises(TypeError, match="agent must be"):
        rollout(object(), GridWorld(), 3)


def test_the_env_must_have_reset_and_step():
    env = GridWorld()
    with pytest.raises(TypeError, match="gymnasium environment"):
        rollout(Agent.like_pymdp_jax(**env.tables()), env.tables(), 3)
