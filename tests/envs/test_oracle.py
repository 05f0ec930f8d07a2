"""The oracle: fewest moves that visit every room, exact on small worlds, bounds on large ones."""

import time
import tracemalloc

import numpy as np
import pytest

from aifgraph.envs import EXACT_ROOM_LIMIT, OracleResult, World, named_world, oracle, parse_layout, random_world


@pytest.mark.parametrize(
    "layout, start, moves",
    [
        ("0 1 2\n5 4 3\n6 7 8", (0, 0), 8),  # a corner: the snake; their code's 4N - 1 = 11 is wrong
        ("0 1 2\n5 4 3\n6 7 8", (1, 1), 8),  # the centre: spiral out through an edge, then round the ring
        ("0 1 2\n5 4 3\n6 7 8", (0, 1), 9),  # an edge: by checkerboard parity no 8-move walk exists
        ("0 1 2", (0, 0), 2),  # corridor from the end
        ("0 1 2", (0, 1), 3),  # corridor from the middle: go to one end and back past the start
        ("0", (0, 0), 0),  # a single room is visited at the start
    ],
)
def test_hand_computed_values(layout, start, moves):
    assert oracle(parse_layout(layout), start).value == moves


def test_t_maze_from_the_stem_end():
    # up the stem (3), out to one arm's end and back (2 + 2), out to the other arm (2)
    assert oracle(named_world("grid_t_maze"), (3, 2)).value == 9


def test_small_world_result_is_exact():
    result = oracle(named_world("grid_4x4"), (0, 0))
    assert result == OracleResult(value=15, exact=True, lower_bound=15, upper_bound=15)


def test_large_world_gives_bounds_that_say_so():
    world = random_world(30, 30, 16, void_fraction=0.3, extra_walls=60, seed=0)
    result = oracle(world, world.rooms[0])
    assert not result.exact
    assert world.n_rooms - 1 <= result.lower_bound < result.upper_bound == result.value


def test_large_world_is_exact_when_the_bounds_meet():
    world = World(np.zeros((30, 30), dtype=int))  # an open grid: a snake from the corner wastes nothing
    assert oracle(world, (0, 0)) == OracleResult(value=899, exact=True, lower_bound=899, upper_bound=899)


def test_exact_limit_chooses_the_search():
    world = named_world("grid_3x3")
    assert oracle(world, (0, 1), exact_limit=world.n_rooms).exact
    bounds = oracle(world, (0, 1), exact_limit=world.n_rooms - 1)
    assert bounds.lower_bound <= 9 <= bounds.upper_bound


def test_named_worlds_from_every_start_are_quick():
    started = time.perf_counter()
    for name in ("grid_4x4", "grid_tolman_maze"):
        world = named_world(name)
        assert all(oracle(world, start).exact for start in world.rooms)
    assert time.perf_counter() - started < 5.0  # 39 searches; about 0.3 s in all


@pytest.mark.parametrize("seed", range(5))
def test_worlds_at_the_exact_limit_take_well_under_a_second(seed):
    world = random_world(6, 6, 3, void_fraction=1 - EXACT_ROOM_LIMIT / 36, extra_walls=3, seed=seed)
    assert world.n_rooms == EXACT_ROOM_LIMIT
    started = time.perf_counter()
    assert oracle(world, world.rooms[0]).exact
    assert time.perf_counter() - started < 1.0  # typically 0.01 to 0.1 s


def test_large_worlds_are_quick():
    world = random_world(30, 30, 16, void_fraction=0.2, extra_walls=40, seed=1)
    started = time.perf_counter()
    oracle(world, world.rooms[0])
    assert time.perf_counter() - started < 2.0  # about 0.1 s


def test_oracle_rejects_bad_arguments():
    world = named_world("grid_t_maze")
    with pytest.raises(ValueError, match=r"start \(1, 0\) is not a room"):
        oracle(world, (1, 0))
    with pytest.raises(TypeError, match="world must be a World"):
        oracle("grid_t_maze", (0, 0))
    with pytest.raises(ValueError, match="exact_limit must be an int in 0..57"):
        oracle(world, (0, 0), exact_limit=100)


def test_a_40000_room_world_gets_its_oracle_without_all_pairs_distances(monkeypatch):
    """At 200x200 the oracle takes single-source distances only (all pairs would be 40,000**2 entries, 12.8 GB)
    and little memory; on an open even grid a walk that never re-enters a room exists from any start, so the
    oracle is ``n - 1`` and proved (no walk makes fewer moves than there are other rooms)."""
    from aifgraph.envs.oracle import _DoorGraph

    world = random_world(200, 200, 16, seed=0)
    assert world.n_rooms == 40_000 and not world.walls
    single_source = _DoorGraph.distances

    def distances(graph, room=None):
        assert room is not None, "all-pairs distances asked for"
        return single_source(graph, room)

    monkeypatch.setattr(_DoorGraph, "distances", distances)
    tracemalloc.start()
    try:
        result = oracle(world, (170, 24))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert result == OracleResult(value=39_999, exact=True, lower_bound=39_999, upper_bound=39_999)
    assert peak < 200 * 2**20, f"{peak / 2**20:.0f} MiB"  # about 40 MiB: neighbour lists and one BFS
