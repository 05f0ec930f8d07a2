"""Reference check: the oracle equals a plain breadth-first search over (room, visited set)."""

from collections import deque

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from aifgraph.envs import MOVES, World, named_world, oracle, random_world
from aifgraph.envs.world import unreachable_room, wall_problem


def brute_force_cover_length(world: World, start) -> int:
    """Fewest moves visiting every room: BFS over (room index, visited bitmask), nothing clever."""
    source = world.index(start)
    everything = (1 << world.n_rooms) - 1
    first = (source, 1 << source)
    distance = {first: 0}
    queue = deque([first])
    while queue:
        room, visited = state = queue.popleft()
        if visited == everything:
            return distance[state]
        for action in MOVES:
            nxt = int(world.successors[room, action])
            successor = (nxt, visited | (1 << nxt))
            if successor not in distance:
                distance[successor] = distance[state] + 1
                queue.append(successor)
    raise AssertionError("some room is unreachable")


@st.composite
def small_worlds(draw):
    """Connected worlds of at most 4x4 cells with void cells and walls drawn freely."""
    rows, cols = draw(st.integers(1, 4)), draw(st.integers(1, 4))
    void = draw(st.lists(st.booleans(), min_size=rows * cols, max_size=rows * cols))
    colours = np.where(np.array(void).reshape(rows, cols), -1, 0)
    assume((colours >= 0).any())
    pairs = [((r, c), (r, c + 1)) for r in range(rows) for c in range(cols - 1)]
    pairs += [((r, c), (r + 1, c)) for r in range(rows - 1) for c in range(cols)]
    candidates = [pair for pair in pairs if wall_problem(colours, *pair) is None]
    walls = draw(st.lists(st.sampled_from(candidates), unique=True, max_size=4)) if candidates else []
    assume(unreachable_room(colours, walls) is None)
    return World(colours, frozenset(walls))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(world=small_worlds(), pick=st.integers(0, 15))
def test_oracle_equals_brute_force_on_small_worlds(world, pick):
    start = world.rooms[pick % world.n_rooms]
    result = oracle(world, start)
    assert result.exact
    assert result.value == brute_force_cover_length(world, start)


@pytest.mark.parametrize("seed", range(12))
def test_oracle_equals_brute_force_on_seeded_random_worlds(seed):
    world = random_world(4, 4, 3, void_fraction=0.2, extra_walls=seed % 4, seed=seed)
    for start in world.rooms[::3]:
        assert oracle(world, start).value == brute_force_cover_length(world, start)


@pytest.mark.parametrize("seed", range(12))
def test_large_world_bounds_bracket_the_minimum(seed):
    world = random_world(4, 4, 2, void_fraction=0.25, extra_walls=seed % 3, seed=seed)
    start = world.rooms[seed % world.n_rooms]
    bounds = oracle(world, start, exact_limit=0)
    assert bounds.lower_bound <= brute_force_cover_length(world, start) <= bounds.upper_bound


@pytest.mark.parametrize("name", ["grid_3x3", "grid_4x4", "grid_t_maze", "grid_donut", "grid_tolman_maze"])
def test_oracle_equals_brute_force_on_named_worlds(name):
    world = named_world(name)
    for start in (world.rooms[0], world.rooms[world.n_rooms // 2]):
        assert oracle(world, start).value == brute_force_cover_length(world, start)
