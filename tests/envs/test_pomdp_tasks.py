"""pymdp's tasks as gymnasium environments (envs.pomdp_tasks): TMaze, CueChaining, GridWorld.

Their tables against pymdp's own are in tests/reference/test_pymdp_envs.py; here, the interface.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from aifgraph.envs import POMDP_TASK_ENV_IDS, CueChaining, GridWorld, TMaze
from aifgraph.models.pomdp import POMDP, Agent

TASKS = [TMaze, CueChaining, GridWorld]


@pytest.mark.parametrize("env_id", POMDP_TASK_ENV_IDS)
def test_each_task_is_registered_and_passes_gymnasiums_env_checker(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("task", TASKS)
def test_tables_build_a_pomdp_and_a_pymdp_jax_agent(task):
    tables = task().tables()
    model = POMDP(**tables)
    assert model.num_obs == task().num_obs and model.num_states == task().num_states
    Agent.like_pymdp_jax(**tables)


@pytest.mark.parametrize("task", TASKS)
def test_tables_are_copies(task):
    env = task()
    env.tables()["A"][0][:] = 0.0
    assert env.A[0].sum() > 0


def test_tmaze_prefers_reward_and_avoids_punishment_by_default():
    C = TMaze().tables()["C"]
    np.testing.assert_array_equal(C[1], [0.0, 2.0, -3.0])
    assert not C[0].any() and not C[2].any()


def test_tables_take_other_preferences():
    C = [np.zeros(5), np.array([0.0, 1.0, -1.0]), np.zeros(3)]
    np.testing.assert_array_equal(TMaze().tables(C=C)["C"][1], C[1])


def test_tables_refuse_preferences_for_another_number_of_modalities():
    with pytest.raises(ValueError, match="one array per modality"):
        TMaze().tables(C=[np.zeros(5)])


@pytest.mark.parametrize("task", TASKS)
def test_observations_are_one_int_per_modality(task):
    env = task()
    observation, info = env.reset(seed=0)
    assert isinstance(observation, tuple) and len(observation) == len(env.num_obs)
    assert all(type(o) is int for o in observation)
    assert env.observation_space.contains(observation)
    assert len(info["state"]) == len(env.num_states)


@pytest.mark.parametrize("task", TASKS)
def test_the_same_seed_gives_the_same_episode(task):
    def episode(seed):
        env = task()
        rng = np.random.default_rng(1)
        trace = [env.reset(seed=seed)[0]]
        for _ in range(15):
            trace.append(env.step([int(rng.integers(n)) for n in env.num_controls])[0])
        return trace

    assert episode(3) == episode(3)


def test_the_cue_is_valid_as_often_as_cue_validity_says():
    env = TMaze(cue_validity=0.8, reward_condition=0)
    env.reset(seed=0)
    cues = [env.step([TMaze.CUE, 0])[0][2] for _ in range(4000)]
    # 4000 draws: the frequency's standard deviation is 0.0063; 0.03 is almost 5 of them
    assert abs(np.mean(np.array(cues) == 1) - 0.8) < 0.03


def test_reset_draws_the_reward_condition_from_d():
    env = TMaze()
    conditions = [env.reset(seed=s)[1]["state"][1] for s in range(200)]
    assert 60 < sum(conditions) < 140


def test_reset_can_start_in_a_given_state():
    observation, info = TMaze(cue_validity=1.0).reset(options={"state": [TMaze.CUE, 1]})
    assert info["state"] == [TMaze.CUE, 1] and observation == (TMaze.CUE, TMaze.NO_OUTCOME, 2)


def test_tmaze_moves_only_between_adjacent_locations():
    env = TMaze()
    env.reset(seed=0)
    assert env.step([TMaze.LEFT, 0])[4]["state"][0] == TMaze.CENTRE  # the arms open off the middle
    assert env.step([TMaze.MIDDLE, 0])[4]["state"][0] == TMaze.MIDDLE
    assert env.step([TMaze.LEFT, 0])[4]["state"][0] == TMaze.LEFT


def test_tmaze_rewards_the_cheese_and_punishes_the_shock():
    env = TMaze(reward_condition=1)
    env.reset(seed=0, options={"state": [TMaze.MIDDLE, 1]})
    _, reward, terminated, truncated, _ = env.step([TMaze.RIGHT, 0])
    assert reward == 1.0 and not terminated and not truncated
    env.reset(seed=0, options={"state": [TMaze.MIDDLE, 1]})
    assert env.step([TMaze.LEFT, 0])[1] == -1.0


def test_cue_chaining_reveals_the_chain():
    env = CueChaining(cue2_state=1, reward_condition=0)
    observation, _ = env.reset(seed=0, options={"state": [2 * 7 + 0, 1, 0]})  # at cue 1
    assert observation[1] == 1 + 1  # cue 1 names cue-2 location L2
    observation = env.reset(seed=0, options={"state": [1 * 7 + 3, 1, 0]})[0]  # at L2, (1, 3)
    assert observation[2] == 1 + 0  # the reward is at the first reward location
    observation = env.reset(seed=0, options={"state": [1 * 7 + 4, 1, 0]})[0]
    _, reward, _, _, _ = env.step([CueChaining.RIGHT, 0, 0])  # onto (1, 5)
    assert reward == 1.0


def test_grid_world_walls_and_edges_stop_a_move():
    env = GridWorld(shape=(2, 2), walls=[(0, 1)], initial_position=(0, 0))
    env.reset(seed=0)
    assert env.step(GridWorld.RIGHT)[0] == (0,)  # into the wall
    assert env.step(GridWorld.UP)[0] == (0,)  # off the grid
    assert env.step(GridWorld.DOWN)[0] == (2,)


def test_grid_world_without_walls_starts_uniformly_over_the_free_cells():
    np.testing.assert_allclose(GridWorld(shape=(2, 2), walls=[(1, 1)]).D[0], [1 / 3, 1 / 3, 1 / 3, 0.0])


@pytest.mark.parametrize("action, message", [
    ([TMaze.CUE], r"one int per state factor \(2"),
    ([5, 0], r"in 0..4, 0..0"),
    ([1, 1], r"in 0..4, 0..0"),
    ([-1, 0], r"in 0..4, 0..0"),
    ([1.0, 0], "one int per state factor"),
    ([True, 0], "one int per state factor"),
    (3, "one int per state factor"),
    ("30", "one int per state factor"),
])
def test_a_bad_action_is_refused_naming_what_is_expected(action, message):
    env = TMaze()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_step_before_reset_is_refused():
    with pytest.raises(RuntimeError, match="reset"):
        TMaze().step([0, 0])


@pytest.mark.parametrize("options, message", [
    ({"state": [5, 0]}, r"options\['state'\]"),
    ({"start": 0}, "unknown keys"),
])
def test_bad_reset_options_are_refused(options, message):
    with pytest.raises(ValueError, match=message):
        TMaze().reset(options=options)


@pytest.mark.parametrize("build, message", [
    (lambda: TMaze(cue_validity=1.2), "cue_validity"),
    (lambda: TMaze(reward_probability=-0.1), "reward_probability"),
    (lambda: TMaze(reward_condition=2), "reward_condition"),
    (lambda: CueChaining(grid_shape=(0, 3)), "grid_shape"),
    (lambda: CueChaining(cue1_location=(5, 0)), "cue1_location"),
    (lambda: CueChaining(reward_locations=((1, 5),)), "exactly two"),
    (lambda: CueChaining(cue2_locations=()), "at least one"),
    (lambda: CueChaining(cue2_state=4), "cue2_state"),
    (lambda: GridWorld(walls=[(3, 0)]), "walls"),
    (lambda: GridWorld(walls=[(0, 0)], initial_position=(0, 0)), "is a wall"),
    (lambda: GridWorld(initial_position=9), "initial_position"),
    (lambda: GridWorld(success_prob=2.0), "success_prob"),
    (lambda: GridWorld(shape=(1, 1), walls=[(0, 0)]), "every cell"),
])
def test_bad_arguments_are_refused_by_name(build, message):
    with pytest.raises(ValueError, match=message):
        build()
