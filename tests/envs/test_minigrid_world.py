"""The MiniGrid build of a world: rooms of coloured floor, walls, open doors where rooms are joined."""

import numpy as np
import pytest
from minigrid.core.world_object import Door, Wall

from aifgraph.envs import RoomFloor, RoomWorldMiniGrid, World, named_world, parse_layout

WALLED = "0 1 #\n2 3 4\nwalls\n1,0 1,1"


def tile_kind(env, x, y):
    tile = env.grid.get(x, y)
    if isinstance(tile, RoomFloor):
        return ("floor", tile.colour)
    if isinstance(tile, Door):
        return ("open door",) if tile.is_open else ("closed door",)
    assert isinstance(tile, Wall), tile
    return ("wall",)


def test_grid_size_follows_rooms_and_room_size():
    env = RoomWorldMiniGrid(layout=WALLED, room_size=5)
    assert (env.width, env.height) == (3 * 6 + 1, 2 * 6 + 1)


@pytest.mark.parametrize("room_size", [3, 5])
def test_every_room_is_a_square_of_its_floor_colour(room_size):
    world = parse_layout(WALLED)
    env = RoomWorldMiniGrid(world, room_size=room_size)
    env.reset(seed=0)
    for row in range(world.shape[0]):
        for col in range(world.shape[1]):
            for dx in range(room_size):
                for dy in range(room_size):
                    x, y = col * env.pitch + 1 + dx, row * env.pitch + 1 + dy
                    expected = ("floor", world.colour((row, col))) if world.is_room((row, col)) else ("wall",)
                    assert tile_kind(env, x, y) == expected


def test_open_doors_exactly_where_rooms_are_joined():
    world = parse_layout(WALLED)
    env = RoomWorldMiniGrid(world)
    env.reset(seed=0)
    doors = {(x, y) for x in range(env.width) for y in range(env.height) if tile_kind(env, x, y) == ("open door",)}
    expected = set()
    for cell in world.rooms:
        for other in world.neighbours(cell):
            (ax, ay), (bx, by) = env.room_centre(cell), env.room_centre(other)
            expected.add(((ax + bx) // 2, (ay + by) // 2))
    assert doors == expected
    assert len(doors) == 4  # 5 adjacent pairs, one walled up


def test_border_and_wall_lines_are_walls():
    env = RoomWorldMiniGrid("grid_3x3")
    env.reset(seed=0)
    assert all(tile_kind(env, x, 0) == ("wall",) for x in range(env.width))
    assert all(tile_kind(env, 0, y) == ("wall",) for y in range(env.height))
    assert tile_kind(env, env.pitch, 1) == ("wall",)  # the wall line beside a door


def test_reset_puts_the_agent_on_the_start_room_centre():
    env = RoomWorldMiniGrid("grid_t_maze")
    env.reset(seed=0, options={"start": (3, 2)})
    assert tuple(env.agent_pos) == env.room_centre((3, 2)) == (2 * 4 + 2, 3 * 4 + 2)
    assert env.room_at(env.agent_pos) == (3, 2)


def test_random_start_is_seeded_and_in_a_room():
    env = RoomWorldMiniGrid("grid_donut")

    def start(seed):
        env.reset(seed=seed)
        return tuple(env.agent_pos), env.agent_dir

    starts = [start(seed) for seed in range(10)]
    assert starts == [start(seed) for seed in range(10)]
    assert len(set(starts)) > 1
    assert all(env.room_at(position) in named_world("grid_donut").rooms for position, _ in starts)


def test_room_at_is_none_on_walls_and_doors():
    env = RoomWorldMiniGrid("grid_3x3")
    assert env.room_at((env.pitch, 2)) is None
    assert env.room_at((1, 1)) == (0, 0)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(world="grid_3x3", room_size=4), "room_size must be an odd int >= 3"),
        (dict(world="grid_3x3", room_size=1), "room_size must be an odd int >= 3"),
        (dict(world=World(np.array([[0, 300]]))), "a MiniGrid world holds at most 256"),
        (dict(world="grid_3x3", layout="0"), "give exactly one of world"),
    ],
)
def test_bad_arguments_are_named(kwargs, fragment):
    with pytest.raises(ValueError) as caught:
        RoomWorldMiniGrid(**kwargs)
    assert fragment in str(caught.value)
