"""Seeded random worlds: connected, of the requested size, reproducible."""

import time

import networkx as nx
import numpy as np
import pytest

from aifgraph.envs import random_world, room_graph


@pytest.mark.parametrize("seed", range(10))
def test_random_world_is_connected(seed):
    world = random_world(8, 9, 4, void_fraction=0.4, extra_walls=5, seed=seed)
    assert nx.is_connected(room_graph(world))


def test_random_world_has_the_requested_size():
    world = random_world(6, 7, 5, void_fraction=0.25, extra_walls=4, seed=1)
    assert world.shape == (6, 7)
    assert world.n_rooms == 42 - round(0.25 * 42)
    assert len(world.walls) == 4


def test_random_world_uses_every_colour():
    world = random_world(5, 5, 7, seed=2)
    assert sorted({world.colour(cell) for cell in world.rooms}) == list(range(7))


def test_one_colour_per_room_means_no_aliasing():
    world = random_world(4, 4, 16, seed=3)
    assert len({world.colour(cell) for cell in world.rooms}) == 16


def test_same_seed_gives_the_same_world():
    first = random_world(10, 10, 6, void_fraction=0.3, extra_walls=8, seed=42)
    again = random_world(10, 10, 6, void_fraction=0.3, extra_walls=8, seed=np.random.default_rng(42))
    assert first == again


def test_different_seeds_give_different_worlds():
    assert random_world(10, 10, 6, void_fraction=0.3, seed=1) != random_world(10, 10, 6, void_fraction=0.3, seed=2)


def test_large_worlds_are_quick():
    started = time.perf_counter()
    world = random_world(60, 60, 16, void_fraction=0.2, extra_walls=200, seed=0)
    elapsed = time.perf_counter() - started
    assert world.n_rooms == 3600 - 720
    assert elapsed < 1.0  # a generous margin: it takes about 0.02 s


def test_too_many_extra_walls_is_rejected_with_the_maximum():
    with pytest.raises(ValueError, match=r"extra_walls must be at most 4 for this world \(12 doors, 9 rooms\)"):
        random_world(3, 3, 2, extra_walls=5, seed=0)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(rows=0, cols=3, n_colours=1), "rows must be an int >= 1"),
        (dict(rows=3, cols=2.5, n_colours=1), "cols must be an int >= 1"),
        (dict(rows=3, cols=3, n_colours=0), "n_colours must be an int in 1..9"),
        (dict(rows=3, cols=3, n_colours=10), "n_colours must be an int in 1..9"),
        (dict(rows=3, cols=3, n_colours=2, void_fraction=1.0), "void_fraction must be a number in [0, 1)"),
        (dict(rows=3, cols=3, n_colours=2, extra_walls=-1), "extra_walls must be an int >= 0"),
    ],
)
def test_bad_generator_arguments_are_named(kwargs, fragment):
    with pytest.raises(ValueError) as caught:
        random_world(**kwargs, seed=0)
    assert fragment in str(caught.value)
