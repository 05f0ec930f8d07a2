"""The room-level gymnasium environment RoomsEnv (aifgraph/Rooms-v0)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from aifgraph.envs import DOWN, LEFT, RIGHT, ROOMS_ENV_ID, STAY, UP, RoomsEnv, named_world

CORRIDOR = "3 4 5"


def test_passes_gymnasiums_env_checker():
    env = gym.make(ROOMS_ENV_ID, world="grid_3x3")
    check_env(env.unwrapped)


def test_make_accepts_layout_text():
    env = gym.make(ROOMS_ENV_ID, layout=CORRIDOR)
    observation, info = env.reset(options={"start": (0, 1)})
    assert observation["colour"] == 4 and info["pose"] == (0, 1)


def test_spaces():
    env = RoomsEnv("grid_4x4_alias")
    assert env.action_space == gym.spaces.Discrete(5)
    assert env.observation_space == gym.spaces.Dict(
        {"colour": gym.spaces.Discrete(6), "doors": gym.spaces.MultiBinary(4)}
    )


def test_reset_at_a_given_start_observes_its_colour_and_doors():
    env = RoomsEnv("grid_3x3")
    observation, info = env.reset(options={"start": (0, 2)})
    assert observation["colour"] == 2
    np.testing.assert_array_equal(observation["doors"], [1, 0, 0, 1])  # LEFT, RIGHT, UP, DOWN
    assert info == {"pose": (0, 2), "moved": False, "kidnapped": False, "slipped": False}


def test_random_start_is_seeded():
    env = RoomsEnv("grid_4x4")
    poses = [env.reset(seed=seed)[1]["pose"] for seed in range(20)]
    assert poses == [env.reset(seed=seed)[1]["pose"] for seed in range(20)]
    assert len(set(poses)) > 1


def test_actions_move_up_down_left_right_on_row_col_poses():
    env = RoomsEnv("grid_3x3")
    env.reset(options={"start": (1, 1)})
    for action, pose in [(UP, (0, 1)), (RIGHT, (0, 2)), (DOWN, (1, 2)), (LEFT, (1, 1)), (STAY, (1, 1))]:
        observation, reward, terminated, truncated, info = env.step(action)
        assert info["pose"] == pose
        assert observation["colour"] == named_world("grid_3x3").colour(pose)
        assert (reward, terminated, truncated) == (0.0, False, False)


def test_blocked_move_keeps_the_pose_and_the_colour():
    env = RoomsEnv(layout=CORRIDOR)
    first, _ = env.reset(options={"start": (0, 0)})
    for action in (LEFT, UP, DOWN):
        observation, _, _, _, info = env.step(action)
        assert info["pose"] == (0, 0) and not info["moved"]
        assert observation["colour"] == first["colour"]


def test_moved_reports_whether_the_room_changed():
    env = RoomsEnv(layout=CORRIDOR)
    env.reset(options={"start": (0, 0)})
    assert env.step(RIGHT)[4]["moved"]
    assert not env.step(STAY)[4]["moved"]


def test_walls_in_the_layout_block_moves_and_close_the_door_mask():
    env = RoomsEnv(layout="0 1\n2 3\nwalls\n0,0 0,1")
    observation, _ = env.reset(options={"start": (0, 0)})
    np.testing.assert_array_equal(observation["doors"], [0, 0, 0, 1])
    assert env.step(RIGHT)[4]["pose"] == (0, 0)


def test_truncates_after_max_steps_and_never_terminates():
    env = RoomsEnv("grid_3x3", max_steps=3)
    env.reset(seed=0)
    outcomes = [env.step(STAY)[2:4] for _ in range(3)]
    assert outcomes == [(False, False), (False, False), (False, True)]


def test_without_max_steps_it_never_truncates():
    env = RoomsEnv("grid_3x3")
    env.reset(seed=0)
    assert not any(env.step(STAY)[3] for _ in range(500))


def test_door_sense_off_hides_the_mask():
    env = RoomsEnv("grid_3x3", door_sense=False)
    observation, _ = env.reset(seed=0)
    assert set(observation) == {"colour"}
    assert set(env.observation_space.spaces) == {"colour"}
    assert set(env.step(RIGHT)[0]) == {"colour"}


def test_kidnapping_moves_the_agent_at_the_given_step():
    env = RoomsEnv("grid_3x3", kidnap={"step": 3, "to": (2, 2)})
    env.reset(options={"start": (0, 0)})
    infos = [env.step(RIGHT)[4] for _ in range(2)]
    assert [info["pose"] for info in infos] == [(0, 1), (0, 2)]
    observation, _, _, _, info = env.step(DOWN)
    assert info == {"pose": (2, 2), "moved": True, "kidnapped": True, "slipped": False}  # moved: the DOWN itself went through
    assert observation["colour"] == 8
    assert env.step(UP)[4]["pose"] == (1, 2)


def test_several_kidnaps_and_a_new_episode_restarts_the_count():
    env = RoomsEnv("grid_3x3", kidnap=[{"step": 1, "to": (2, 0)}, {"step": 2, "to": (0, 2)}])
    for _ in range(2):
        env.reset(options={"start": (1, 1)})
        assert [env.step(STAY)[4]["pose"] for _ in range(3)] == [(2, 0), (0, 2), (0, 2)]


def test_step_before_reset_is_refused():
    with pytest.raises(RuntimeError, match="reset"):
        RoomsEnv("grid_3x3").step(STAY)


@pytest.mark.parametrize(
    "kwargs, error, fragment",
    [
        (dict(), ValueError, "give exactly one of world"),
        (dict(world="grid_3x3", layout=CORRIDOR), ValueError, "give exactly one of world"),
        (dict(world="nowhere"), ValueError, "known names: grid_3x3"),
        (dict(world=3), TypeError, "world must be a World or a world name"),
        (dict(world="grid_3x3", door_sense="yes"), TypeError, "door_sense must be a bool"),
        (dict(world="grid_3x3", max_steps=0), ValueError, "max_steps must be None or an int >= 1"),
        (dict(world="grid_3x3", kidnap={"step": 0, "to": (0, 0)}), ValueError, "'step' must be an int >= 1"),
        (dict(world="grid_3x3", kidnap={"to": (0, 0)}), ValueError, "keys 'step' and 'to'"),
        (dict(world="grid_t_maze", kidnap={"step": 2, "to": (1, 0)}), ValueError, "kidnap 'to' (1, 0) is not a room"),
        (dict(world="grid_3x3", kidnap=[{"step": 2, "to": (0, 0)}] * 2), ValueError, "two events at step 2"),
        (dict(world="grid_3x3", kidnap="soon"), TypeError, "kidnap must be None, a dict or a list"),
    ],
)
def test_bad_constructor_arguments_are_named(kwargs, error, fragment):
    with pytest.raises(error) as caught:
        RoomsEnv(**kwargs)
    assert fragment in str(caught.value)


def test_bad_reset_options_and_actions_are_named():
    env = RoomsEnv("grid_t_maze")
    with pytest.raises(ValueError, match=r"options\['start'\] \(1, 1\) is not a room"):
        env.reset(options={"start": (1, 1)})
    with pytest.raises(ValueError, match="unknown keys"):
        env.reset(options={"begin": (0, 0)})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be an int in 0..4"):
        env.step(5)
