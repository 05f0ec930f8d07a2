"""MiniGridRooms (aifgraph/MiniGridRooms-v0): the room-level interface driven through a real MiniGrid agent."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from minigrid.core.world_object import Wall

from aifgraph.envs import (
    DOWN,
    LEFT,
    MINIGRID_ROOMS_ENV_ID,
    N_ACTIONS,
    RIGHT,
    STAY,
    UP,
    WORLD_NAMES,
    MiniGridRooms,
    RoomsEnv,
)

WALK_STEPS = 120


def test_passes_gymnasiums_env_checker():
    env = gym.make(MINIGRID_ROOMS_ENV_ID, world="grid_t_maze")
    check_env(env.unwrapped)


def test_same_spaces_as_the_rooms_env():
    for door_sense in (True, False):
        mini, rooms = MiniGridRooms("grid_donut", door_sense=door_sense), RoomsEnv("grid_donut", door_sense=door_sense)
        assert mini.observation_space == rooms.observation_space
        assert mini.action_space == rooms.action_space


def assert_walks_agree(mini, rooms, seed, steps=WALK_STEPS):
    """Same start, same seeded random actions: same observations and the same info at every step."""
    actions = np.random.default_rng(seed).integers(N_ACTIONS, size=steps)
    observation, info = mini.reset(seed=seed)
    expected, expected_info = rooms.reset(options={"start": info["pose"]})
    for action in [None, *actions]:
        if action is not None:
            observation, *_, info = mini.step(int(action))
            expected, *_, expected_info = rooms.step(int(action))
        assert info == expected_info
        assert set(observation) == set(expected)
        for key in expected:
            np.testing.assert_array_equal(observation[key], expected[key], err_msg=f"{key} at {info['pose']}")


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_agrees_with_the_rooms_env_along_a_random_walk(name):
    assert_walks_agree(MiniGridRooms(name), RoomsEnv(name), seed=WORLD_NAMES.index(name))


def test_agrees_with_walls_in_the_layout_and_bigger_rooms():
    layout = "0 1 2\n3 4 5\n6 7 8\nwalls\n0,0 0,1\n1,1 2,1\n1,2 2,2"
    mini = MiniGridRooms(layout=layout, room_size=5, agent_view_size=7)
    assert_walks_agree(mini, RoomsEnv(layout=layout), seed=7)


def test_agrees_without_door_sense_and_with_kidnapping():
    kidnap = [{"step": 5, "to": (2, 2)}, {"step": 9, "to": (0, 0)}]
    mini = MiniGridRooms("grid_3x3_alias", door_sense=False, kidnap=kidnap)
    assert_walks_agree(mini, RoomsEnv("grid_3x3_alias", door_sense=False, kidnap=kidnap), seed=3, steps=20)


def test_doors_and_moves_come_from_what_the_agent_sees():
    env = MiniGridRooms("grid_3x3")
    env.reset(seed=0, options={"start": (0, 0)})
    (x, y), (other_x, other_y) = env.minigrid.room_centre((0, 0)), env.minigrid.room_centre((0, 1))
    env.minigrid.grid.set((x + other_x) // 2, y, Wall())  # brick up the door to the right in MiniGrid only
    observation, _, _, _, info = env.step(STAY)
    np.testing.assert_array_equal(observation["doors"], [0, 0, 0, 1])
    assert env.step(RIGHT)[4]["pose"] == (0, 0)
    assert env.step(DOWN)[4]["pose"] == (1, 0)


def test_a_move_walks_the_minigrid_agent_to_the_next_room_centre():
    env = MiniGridRooms("grid_3x3")
    env.reset(seed=0, options={"start": (1, 1)})
    for action, pose in [(UP, (0, 1)), (LEFT, (0, 0)), (DOWN, (1, 0)), (RIGHT, (1, 1))]:
        env.step(action)
        assert tuple(env.minigrid.agent_pos) == env.minigrid.room_centre(pose)


def test_render_is_the_whole_world():
    env = MiniGridRooms("grid_t_maze", render_mode="rgb_array", tile_size=8)
    env.reset(seed=0)
    picture = env.render()
    assert picture.shape == ((4 * 4 + 1) * 8, (5 * 4 + 1) * 8, 3) and picture.dtype == np.uint8


def test_render_without_a_render_mode_gives_nothing():
    env = MiniGridRooms("grid_t_maze")
    env.reset(seed=0)
    assert env.render() is None


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(agent_view_size=3), "agent_view_size must be at least room_size + 2 = 5"),
        (dict(room_size=5, agent_view_size=5), "agent_view_size must be at least room_size + 2 = 7"),
        (dict(agent_view_size=8), "agent_view_size must be an odd int >= 3"),
        (dict(render_mode="human"), "render_mode must be None or 'rgb_array'"),
    ],
)
def test_bad_arguments_are_named(kwargs, fragment):
    with pytest.raises(ValueError) as caught:
        MiniGridRooms("grid_3x3", **kwargs)
    assert fragment in str(caught.value)
