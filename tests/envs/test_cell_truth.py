"""Ground truth at cell level: hand-built grids, the project's worlds at tile level, MiniGrid's MultiRoom."""

import numpy as np
import pytest

from aifgraph.envs import named_world, room_graph
from aifgraph.envs.cell_truth import cell_truth
from aifgraph.envs.minigrid_cells import MiniGridTask, make_task


def test_rooms_doors_openings_locked_doors_and_goals_by_hand(grid_of):
    grid = grid_of(["###########",
                    "#..#..#..g#",
                    "#..c.....##",
                    "#..#..#..l.",
                    "###########"])
    truth = cell_truth(grid, (1, 1))
    # room A (x 1-2), room B (x 4-5), room C (x 7-8) with the goal cell next to it; the locked door and the
    # cell behind it are out of reach; the gap at (6, 2) is an opening, the door at (3, 2) a door
    assert truth.n_reachable == 6 + 1 + 6 + 1 + 6 + 1
    assert not truth.reachable[9, 3] and not truth.reachable[10, 3]
    assert truth.reachable[9, 1]
    assert truth.n_rooms == 3
    assert truth.doorways[3, 2] and truth.doorways[6, 2] and truth.doorways.sum() == 2
    a, b, c = truth.room[1, 1], truth.room[4, 1], truth.room[7, 1]
    assert len({a, b, c}) == 3
    assert truth.room_edges == {tuple(sorted((a, b))), tuple(sorted((b, c)))}
    assert truth.room[9, 1] == c  # the goal cell joins the room it lies in
    assert truth.coverage(truth.reachable) == 1.0


def test_a_corridor_one_cell_wide_is_one_doorway_and_a_gap_into_a_pocket_makes_the_pocket_a_place(grid_of):
    grid = grid_of(["#####",
                    "#...#",
                    "#...#",
                    "##.##",
                    "##.##",
                    "#...#",
                    "#####"])
    truth = cell_truth(grid, (1, 1))
    assert truth.n_rooms == 2 and truth.room_edges == {(0, 1)}
    assert truth.doorways[2, 3] and truth.doorways[2, 4] and truth.doorways.sum() == 2
    pocket = cell_truth(grid_of(["#####", "#...#", "##.##", "##.##", "#####"]), (1, 1))
    assert pocket.n_rooms == 2 and pocket.room_edges == {(0, 1)}
    assert pocket.room[2, 2] == -1 and pocket.room[2, 3] != pocket.room[1, 1]


def test_a_start_that_cannot_be_stood_on_and_a_bad_grid_are_refused(grid_of):
    grid = grid_of(["###", "#.#", "###"])
    with pytest.raises(ValueError, match="start"):
        cell_truth(grid, (0, 0))
    with pytest.raises(ValueError, match="W, H, 3"):
        cell_truth(grid[..., 0], (1, 1))


@pytest.mark.parametrize("name", ["grid_3x3", "grid_t_maze", "grid_donut"])
def test_a_world_at_tile_level_has_its_rooms_and_doors(name):
    task = MiniGridTask(world=name, room_size=5)
    task.env.reset(seed=0)
    world, truth = named_world(name), task.truth
    assert truth.n_rooms == world.n_rooms
    assert truth.n_reachable == world.n_rooms * 25 + len(room_graph(world).edges)
    assert len(truth.room_edges) == len(room_graph(world).edges)


@pytest.mark.parametrize("seed", range(4))
def test_multiroom_n6_is_a_chain_of_six_rooms(seed):
    task = make_task("MiniGrid-MultiRoom-N6-v0")
    task.env.reset(seed=seed)
    truth = task.truth
    assert truth.n_rooms == 6
    assert len(truth.room_edges) == 5
    degrees = np.bincount(np.array(sorted(truth.room_edges)).ravel(), minlength=6)
    assert sorted(degrees) == [1, 1, 2, 2, 2, 2]
