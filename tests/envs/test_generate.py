"""Seeded random worlds: connected, of the requested size, reproducible."""

import time

import networkx as nx
import numpy as np
import pytest

from aifgraph.envs import parse_random_spec, random_world, random_world_of_spec, room_graph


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


def test_a_random_world_spec_names_the_generated_world():
    world = random_world_of_spec("random:12x9:5:3")
    assert world == random_world(12, 9, 5, seed=3) and world.name == "random:12x9:5:3"
    assert parse_random_spec("random:200x200:16:0") == (200, 200, 16, 0)


@pytest.mark.parametrize("spec, fragment", [
    ("random:12x9:5", "random:ROWSxCOLS:COLOURS:SEED, e.g. random:200x200:16:0, got 'random:12x9:5'"),
    ("rand:12x9:5:3", "got 'rand:12x9:5:3'"),
    ("random:12by9:5:3", "got 'random:12by9:5:3'"),
    ("random:12x9:five:3", "whole numbers"),
    ("random:0x9:1:3", "ROWS and COLS must be >= 1"),
    ("random:2x2:5:3", r"COLOURS must be in 1\.\.4"),
    ("random:2x2:0:3", r"COLOURS must be in 1\.\.4"),
    ("random:2x2:1:-3", "SEED must be >= 0"),
])
def test_a_bad_random_world_spec_is_refused_showing_the_form(spec, fragment):
    with pytest.raises(ValueError, match=fragment):
        parse_random_spec(spec)
