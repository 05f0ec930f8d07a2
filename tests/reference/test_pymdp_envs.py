"""pymdp's task environments and its ``rollout`` against :mod:`envs.pomdp_tasks` and :func:`models.pomdp.rollout`.

The tables: ``A``, ``B``, ``D`` and the dependency lists of ``TMaze``, ``CueChaining`` and ``GridWorld`` equal
those of ``pymdp.envs.TMaze``, ``CueChainingEnv`` and ``GridWorld`` built with the same arguments (to 1e-12:
pymdp builds them in float64 here, JAX_ENABLE_X64 being set by the conftest, so only rounding could differ).

The loop: pymdp's ``rollout(agent, env, num_timesteps=T)`` takes ``T + 1`` steps; ours with ``steps = T + 1``
must give the same observations, actions, beliefs and policy posteriors. Where the environment draws nothing
(the T-maze with a valid cue, certain outcomes and the reward's arm fixed) both loops run in their own
environments; where it draws, pymdp's draws come from JAX keys, so its observations are replayed to ours by
an environment that plays them back. Both agents choose deterministically (the argmax of ``q(pi)``), so equal
actions mean equal argmaxes; beliefs and ``q(pi)`` agree to 1e-12 (measured on the noisy T-maze's 20 trials:
at most 1.1e-16 apart in ``q(pi)``, 1.7e-49 in the beliefs).
"""

import numpy as np
import pytest

from aifgraph.envs import CueChaining, GridWorld, TMaze
from aifgraph.models.pomdp import Agent, rollout

POLICY_LEN = 3
TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def pymdp_envs(pymdp_jax):
    return pytest.importorskip("pymdp.envs")


def assert_same_tables(ours, theirs):
    for name in ("A", "B", "D"):
        mine, yours = getattr(ours, name), [np.asarray(x) for x in getattr(theirs, name)]
        assert len(mine) == len(yours), name
        for i, (a, b) in enumerate(zip(mine, yours)):
            assert a.shape == b.shape, f"{name}[{i}]"
            np.testing.assert_allclose(a, b, atol=TOLERANCE, rtol=0, err_msg=f"{name}[{i}]")
    assert ours.A_dependencies == [list(d) for d in theirs.A_dependencies]
    assert ours.B_dependencies == [list(d) for d in theirs.B_dependencies]


@pytest.mark.parametrize("kwargs", [
    {},
    dict(reward_probability=0.8, punishment_probability=0.7, cue_validity=0.6, reward_condition=1),
    dict(reward_probability=0.9, cue_validity=1.0, reward_condition=0, dependent_outcomes=True),
])
def test_tmaze_tables_are_pymdps(pymdp_envs, kwargs):
    assert_same_tables(TMaze(**kwargs), pymdp_envs.TMaze(**kwargs))


@pytest.mark.parametrize("kwargs", [
    {},
    dict(cue2_state=2, reward_condition=1),
    dict(grid_shape=(4, 5), start_location=(3, 4), cue1_location=(0, 0), cue2_locations=((1, 1), (2, 3)),
         reward_locations=((0, 4), (3, 0))),
])
def test_cue_chaining_tables_are_pymdps(pymdp_envs, kwargs):
    assert_same_tables(CueChaining(**kwargs), pymdp_envs.CueChainingEnv(**kwargs))


@pytest.mark.parametrize("kwargs", [
    {},
    dict(shape=(4, 5), walls=[(1, 1), (2, 3)], initial_position=(0, 4)),
    dict(shape=(3, 4), walls=[(0, 1)], initial_position=5, include_stay=False, success_prob=0.8),
    dict(shape=(2, 3), walls=[(1, 2)], success_prob=0.5),
])
def test_grid_world_tables_are_pymdps(pymdp_envs, kwargs):
    assert_same_tables(GridWorld(**kwargs), pymdp_envs.GridWorld(**kwargs))


def pymdp_rollout(pymdp_jax, pymdp_envs, agent_tables, env, steps, trials, seed):
    """pymdp's ``rollout`` of its JAX Agent (built from ``agent_tables``) in its ``env``, ``trials`` at once:
    ``(observations (trials, steps + 1, M), actions (trials, steps + 1, F), qs per factor, q_pi)``."""
    jnp = pymdp_jax.jnp
    arrays = {k: [jnp.asarray(x) for x in v] if k in ("A", "B", "C", "D") else v for k, v in agent_tables.items()}
    agent = pymdp_jax.agent.Agent(**arrays, policy_len=POLICY_LEN, batch_size=trials)
    # under float64 the rollout's first action must be int64 like the agent's later ones
    start = {"action": -jnp.ones((trials, len(agent_tables["B"])), dtype=jnp.int64)}
    _, info = pymdp_envs.rollout(agent, env, steps, pymdp_jax.jax.random.PRNGKey(seed), initial_carry=start)
    observations = np.stack([np.asarray(o)[:, :, 0] for o in info["observation"]], axis=-1).astype(np.int64)
    qs = [np.asarray(q).reshape(trials, steps + 1, -1) for q in info["qs"]]
    return observations, np.asarray(info["action"]), qs, np.asarray(info["qpi"])


@pytest.mark.filterwarnings("ignore:jax.nn.one_hot input should be integer-typed:DeprecationWarning")
@pytest.mark.parametrize("reward_condition", [0, 1])
def test_rollout_is_pymdps_in_the_deterministic_tmaze(pymdp_jax, pymdp_envs, reward_condition):
    # A valid cue, certain outcomes, the cheese's arm fixed: neither environment draws anything, so each
    # loop runs in its own environment. The agent does not know the arm (its D is the uniform one).
    steps = 6
    process = dict(reward_probability=1.0, punishment_probability=1.0, cue_validity=1.0)
    tables = TMaze(**process).tables()
    obs, actions, qs, q_pi = pymdp_rollout(
        pymdp_jax, pymdp_envs, tables, pymdp_envs.TMaze(**process, reward_condition=reward_condition), steps, 1, 0)
    record = rollout(Agent.like_pymdp_jax(**tables, policy_len=POLICY_LEN),
                     TMaze(**process, reward_condition=reward_condition), steps + 1, seed=0)
    np.testing.assert_array_equal(record.observations, obs[0])
    np.testing.assert_array_equal(record.actions, actions[0])
    for f in range(2):
        np.testing.assert_allclose(record.qs[f], qs[f][0], atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(record.q_pi, q_pi[0], atol=TOLERANCE, rtol=0)
    # to the cue, back to the centre, to the middle, into the cheese's arm: rewarded
    assert record.actions[:4, 0].tolist() == [TMaze.CUE, TMaze.CENTRE, TMaze.MIDDLE, TMaze.LEFT + reward_condition]
    assert record.rewards[3] == 1.0


class Replay(TMaze):
    """The T-maze that plays back recorded observations (one trial's ``(steps, M)``), whatever the actions."""

    def __init__(self, observations, **kwargs):
        super().__init__(**kwargs)
        self.recorded = observations

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed, options=options)
        self.t = 0
        return tuple(int(o) for o in self.recorded[0]), {}

    def step(self, action):
        super().step(action)
        self.t += 1
        observation = tuple(int(o) for o in self.recorded[min(self.t, len(self.recorded) - 1)])
        return observation, self.reward(observation), False, False, {}


@pytest.mark.filterwarnings("ignore:jax.nn.one_hot input should be integer-typed:DeprecationWarning")
def test_rollout_is_pymdps_in_the_noisy_tmaze_on_pymdps_draws(pymdp_jax, pymdp_envs):
    trials, steps = 20, 6
    process = dict(reward_probability=0.9, cue_validity=0.95)
    tables = TMaze(**process).tables()
    obs, actions, qs, q_pi = pymdp_rollout(pymdp_jax, pymdp_envs, tables, pymdp_envs.TMaze(**process), steps,
                                           trials, 0)
    agent = Agent.like_pymdp_jax(**tables, policy_len=POLICY_LEN)
    for trial in range(trials):
        record = rollout(agent, Replay(obs[trial], **process), steps + 1, seed=trial)
        np.testing.assert_array_equal(record.observations, obs[trial])
        np.testing.assert_array_equal(record.actions, actions[trial])
        for f in range(2):
            np.testing.assert_allclose(record.qs[f], qs[f][trial], atol=TOLERANCE, rtol=0)
        np.testing.assert_allclose(record.q_pi, q_pi[trial], atol=TOLERANCE, rtol=0)
    assert {1, 2} <= set(actions[:, :, 0].ravel().tolist())  # both arms chosen: the trials differ
