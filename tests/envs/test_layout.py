"""The layout text format, its errors, the World it builds and the named worlds."""

import numpy as np
import pytest

from aifgraph.envs import (
    DOWN,
    LEFT,
    RIGHT,
    STAY,
    UP,
    VOID,
    WORLD_NAMES,
    LayoutError,
    World,
    format_layout,
    named_world,
    parse_layout,
)

TWO_BY_TWO_WITH_WALL = """
; four rooms; the top two are not joined directly
0 1   ; a trailing comment
2 3

walls
0,0 0,1
"""


def test_layout_gives_colours_rooms_and_walls():
    world = parse_layout(TWO_BY_TWO_WITH_WALL)
    np.testing.assert_array_equal(world.colours, [[0, 1], [2, 3]])
    assert world.rooms == ((0, 0), (0, 1), (1, 0), (1, 1))
    assert world.walls == frozenset({((0, 0), (0, 1))})
    assert world.n_rooms == 4 and world.n_colours == 4


def test_void_cells_are_minus_one_and_not_rooms():
    world = parse_layout("0 # 1\n2 3 4")
    assert world.colours[0, 1] == VOID
    assert not world.is_room((0, 1))
    assert (0, 1) not in world.rooms
    assert world.index((1, 0)) == 2  # row-major over rooms only


def test_n_colours_is_one_more_than_the_largest_colour():
    assert parse_layout("0 5").n_colours == 6


def test_moves_follow_doors_walls_border_and_void():
    world = parse_layout("0 1 #\n2 3 4\nwalls\n1,0 1,1")
    assert world.move((1, 1), UP) == (0, 1)
    assert world.move((1, 1), RIGHT) == (1, 2)
    assert world.move((1, 1), LEFT) == (1, 1)  # walled up
    assert world.move((1, 2), UP) == (1, 2)  # void above
    assert world.move((1, 2), RIGHT) == (1, 2)  # border
    assert world.move((0, 0), DOWN) == (1, 0)
    assert world.move((0, 0), STAY) == (0, 0)


def test_open_moves_are_in_left_right_up_down_order():
    world = parse_layout("0 1 #\n2 3 4\nwalls\n1,0 1,1")
    np.testing.assert_array_equal(world.open_moves((1, 1)), [False, True, True, False])
    assert world.neighbours((1, 1)) == [(1, 2), (0, 1)]


def test_format_layout_round_trips():
    for text in (TWO_BY_TWO_WITH_WALL, "0 # 12\n3 4 5"):
        world = parse_layout(text)
        assert parse_layout(format_layout(world)) == world


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("0 1\n2", "line 2, column 2: ragged rows: this row has 1 cells, the first row has 2"),
        ("0 1\n2 3 4", "line 2, column 5: ragged rows"),
        ("0 1\n2 x", "line 2, column 3: unknown token 'x' (expected a non-negative integer or '#')"),
        ("0 -1", "line 1, column 3: unknown token '-1'"),
        ("  0 1.5", "line 1, column 5: unknown token '1.5'"),
        ("0 256", "line 1, column 3: colour 256 is out of range: colours are 0 .. 255"),
        ("0\n9223372036854775808", "line 2, column 1: colour 9223372036854775808 is out of range"),
        ("# #\n# #", "line 1: no room"),
        ("; only a comment\n", "line 1: no grid rows"),
        ("0 1\n2 3\nwalls\n0,0 1,1", "line 4, column 1: wall between (0, 0) and (1, 1): the cells are not adjacent"),
        ("0 #\n2 3\nwalls\n0,0 0,1", "line 4, column 1: wall between (0, 0) and (0, 1): (0, 1) is void"),
        ("0 1\nwalls\n 0,1 0,2", "line 3, column 2: wall between (0, 1) and (0, 2): (0, 2) is outside the 1x2 grid"),
        ("0 1\nwalls\n0,0", "line 3, column 1: a wall line needs two cells"),
        ("0 1\nwalls\n0,0 0;1", "line 3, column 5: unknown token '0' (expected a cell 'row,col')"),
        ("0 1\nwalls\n0,0 a,1", "line 3, column 5: unknown token 'a,1'"),
        ("0 1 2\nwalls\n0,0 0,1\n0,1 0,0", "line 4, column 1: the same wall was already given on line 3"),
        ("0 1\nwalls\nwalls", "line 3, column 1: a second 'walls' line"),
        ("0 # 1", "line 1, column 5: rooms not all connected: room (0, 2) cannot be reached from room (0, 0)"),
        ("0 1\n2 3\nwalls\n0,0 0,1\n1,0 1,1", "line 1, column 3: rooms not all connected"),
    ],
)
def test_bad_layout_is_reported_with_line_and_column(text, fragment):
    with pytest.raises(LayoutError) as caught:
        parse_layout(text)
    assert fragment in str(caught.value)


def test_the_largest_colour_a_minigrid_observation_carries_is_a_colour():
    assert parse_layout("0 255").n_colours == 256


def test_layout_error_is_a_value_error_with_position():
    with pytest.raises(ValueError) as caught:
        parse_layout("0 1\n2 x")
    assert (caught.value.line, caught.value.column) == (2, 3)


def test_layout_must_be_text():
    with pytest.raises(TypeError, match="text must be a layout string"):
        parse_layout(["0 1"])


@pytest.mark.parametrize(
    "colours, walls, fragment",
    [
        ([[0.0, 1.0]], (), "colours must be a 2-D array of integers"),
        ([0, 1], (), "colours must be a 2-D array of integers"),
        ([[0, -2]], (), "colours must be >= 0 for a room or -1 for void"),
        ([[-1, -1]], (), "colours has no room"),
        ([[0, 1]], [((0, 0), (0, 2))], "walls: wall between (0, 0) and (0, 2): (0, 2) is outside"),
        ([[0, 1]], [((0, 0),)], "walls must hold pairs of (row, col) cells"),
        ([[0, 1]], [((0, 0), (0, 1))], "rooms not all connected"),
    ],
)
def test_world_rejects_bad_arguments(colours, walls, fragment):
    with pytest.raises((TypeError, ValueError)) as caught:
        World(np.array(colours), walls)
    assert fragment in str(caught.value)


def test_world_rejects_a_cell_that_is_not_a_room():
    world = parse_layout("0 #")
    with pytest.raises(ValueError, match=r"cell \(0, 1\) is not a room"):
        world.move((0, 1), LEFT)
    with pytest.raises(ValueError, match="cell must be a"):
        world.colour("a")


def test_world_rejects_a_bad_action():
    world = parse_layout("0 1")
    with pytest.raises(ValueError, match="action must be in 0..4"):
        world.move((0, 0), 5)
    with pytest.raises(TypeError, match="action must be an int"):
        world.move((0, 0), 1.0)


def test_world_arrays_are_read_only():
    world = parse_layout("0 1")
    with pytest.raises(ValueError):
        world.colours[0, 0] = 3
    with pytest.raises(ValueError):
        world.successors[0, 0] = 1


PAPER_SHAPES = {
    "grid_3x3": ((3, 3), 9, 9),
    "grid_3x3_alias": ((3, 3), 9, 5),
    "grid_4x4": ((4, 4), 16, 16),
    "grid_4x4_alias": ((4, 4), 16, 6),
    "grid_t_maze": ((4, 5), 8, 8),
    "grid_t_maze_alias": ((4, 5), 8, 4),
    "grid_donut": ((4, 5), 14, 14),
    "grid_tolman_maze": ((7, 6), 23, 15),
}


def test_the_eight_named_worlds_are_built_in():
    assert set(WORLD_NAMES) == set(PAPER_SHAPES)


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_named_world_has_the_papers_shape(name):
    shape, n_rooms, n_colours = PAPER_SHAPES[name]
    world = named_world(name)
    assert world.shape == shape and world.n_rooms == n_rooms and world.n_colours == n_colours
    assert world.name == name and not world.walls


def test_named_world_colours_match_the_paper():
    np.testing.assert_array_equal(named_world("grid_3x3").colours, [[0, 1, 2], [5, 4, 3], [6, 7, 8]])
    np.testing.assert_array_equal(named_world("grid_donut").colours[1:3, 1:4], np.full((2, 3), VOID))
    assert named_world("grid_tolman_maze").colours[6].tolist() == [7, 8, 9, 10, 5, 11]


def test_unknown_world_name_lists_the_known_names():
    with pytest.raises(ValueError) as caught:
        named_world("grid_5x5")
    assert "grid_5x5" in str(caught.value)
    assert all(name in str(caught.value) for name in WORLD_NAMES)
