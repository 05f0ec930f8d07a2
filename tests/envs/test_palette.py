"""The floor palette: the paper's sixteen names, distinct colours, MiniGrid's tables left alone."""

import copy
import itertools

import minigrid.core.constants as minigrid_constants
import numpy as np
import pytest
from minigrid.core.world_object import Floor

from aifgraph.envs import COLOUR_NAMES, MiniGridRooms, RoomFloor, colour_name, colour_rgb, palette

PAPER_NAMES = (
    "red green blue purple yellow grey brown magenta khaki lilac turquoise orange "
    "light-pink olive light-green lavender"
).split()
MIN_DISTANCE = 50.0
"""Least RGB distance between two of the sixteen floor colours, or a floor and the grey wall or black door."""


def tile(obj) -> np.ndarray:
    """What ``obj.render`` draws on a blank 32x32 tile (MiniGrid's tile cache is not involved)."""
    img = np.zeros((32, 32, 3), dtype=np.uint8)
    obj.render(img)
    return img


def test_names_are_the_papers():
    assert COLOUR_NAMES == tuple(name.replace("-", " ") for name in PAPER_NAMES)
    assert [colour_name(i) for i in (0, 15, 16, 200)] == ["red", "lavender", "colour 16", "colour 200"]


def test_sixteen_floor_colours_are_far_apart_and_apart_from_walls_and_doors():
    colours = np.vstack([palette(16), minigrid_constants.COLORS["grey"], [0, 0, 0]]).astype(float)
    for a, b in itertools.combinations(range(len(colours)), 2):
        assert np.linalg.norm(colours[a] - colours[b]) >= MIN_DISTANCE, (a, b)


def test_every_index_a_minigrid_observation_can_carry_has_its_own_colour():
    assert len({tuple(rgb) for rgb in palette(256)}) == 256


@pytest.mark.parametrize("index", range(6))
def test_minigrids_six_colours_draw_exactly_like_minigrids_own_floor(index):
    # MiniGrid caches tiles by encoding, shared by RoomFloor and Floor: the two must draw the same tile
    name = COLOUR_NAMES[index]
    assert minigrid_constants.COLOR_TO_IDX[name] == index
    np.testing.assert_array_equal(tile(RoomFloor(index)), tile(Floor(name)))


@pytest.mark.parametrize("index", [0, 9, 15, 40])
def test_room_floor_encodes_its_colour_index(index):
    assert RoomFloor(index).encode() == (minigrid_constants.OBJECT_TO_IDX["floor"], index, 0)
    assert tuple(tile(RoomFloor(index))[16, 16]) == colour_rgb(index)


def test_minigrids_colour_tables_are_left_unchanged():
    tables = ("COLORS", "COLOR_NAMES", "COLOR_TO_IDX", "IDX_TO_COLOR", "OBJECT_TO_IDX")
    before = {name: copy.deepcopy(getattr(minigrid_constants, name)) for name in tables}
    env = MiniGridRooms("grid_4x4", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(1)
    env.render()
    for name in tables:
        after = getattr(minigrid_constants, name)
        if name == "COLORS":
            assert list(after) == list(before[name])
            assert all(np.array_equal(after[key], before[name][key]) for key in after)
        else:
            assert after == before[name]


def test_rendered_rooms_show_their_palette_colour():
    env = MiniGridRooms("grid_4x4", render_mode="rgb_array", tile_size=16)
    env.reset(seed=0, options={"start": (0, 0)})
    picture = env.render()
    pitch = env.minigrid.pitch
    for row, col in env.world.rooms:
        x, y = col * pitch + 1, row * pitch + 1  # top-left floor tile of the room; the agent is on the centre
        assert tuple(picture[y * 16 + 8, x * 16 + 8]) == colour_rgb(env.world.colour((row, col)))


def test_bad_colour_index_is_named():
    with pytest.raises(ValueError, match="index must be a non-negative int"):
        colour_rgb(-1)
    with pytest.raises(ValueError, match="n_colours must be a non-negative int"):
        palette(2.0)
