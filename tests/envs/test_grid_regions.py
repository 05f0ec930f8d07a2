"""Cutting cells into places at doorways, against a cell-by-cell flood fill on random grids."""

import numpy as np
import pytest

from aifgraph.envs.grid_regions import cut_into_places, openings

STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def _components(cells: set[tuple[int, int]], shape) -> list[list[tuple[int, int]]]:
    """The 4-connected components of ``cells``, numbered as a raster scan first meets them."""
    seen, found = set(), []
    for start in ((x, y) for x in range(shape[0]) for y in range(shape[1])):
        if start not in cells or start in seen:
            continue
        part, todo = [], [start]
        seen.add(start)
        while todo:
            x, y = todo.pop()
            part.append((x, y))
            for dx, dy in STEPS:
                nxt = (x + dx, y + dy)
                if nxt in cells and nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        found.append(part)
    return found


def _brute_force(traversable, doors):
    shape = traversable.shape
    doorway = traversable & (doors | openings(traversable))
    free = {(x, y) for x, y in zip(*np.nonzero(traversable & ~doorway))}
    place = np.full(shape, -1)
    for label, part in enumerate(_components(free, shape)):
        for cell in part:
            place[cell] = label
    joined, edges = np.zeros(shape, dtype=bool), set()
    for group in _components({(x, y) for x, y in zip(*np.nonzero(doorway))}, shape):
        around = sorted({int(place[x + dx, y + dy]) for x, y in group for dx, dy in STEPS
                         if 0 <= x + dx < shape[0] and 0 <= y + dy < shape[1] and place[x + dx, y + dy] >= 0})
        if len(around) == 1:
            for cell in group:
                place[cell] = around[0]
        elif len(around) > 1:
            for cell in group:
                joined[cell] = True
            edges.update((a, b) for i, a in enumerate(around) for b in around[i + 1:])
    return place, joined, frozenset(edges)


@pytest.mark.parametrize("seed", range(4))
def test_places_doorways_and_edges_equal_a_flood_fill(seed):
    rng = np.random.default_rng(seed)
    for _ in range(60):
        width, height = (int(v) for v in rng.integers(1, 12, 2))
        traversable = rng.random((width, height)) < rng.uniform(0.3, 0.95)
        doors = rng.random((width, height)) < rng.uniform(0.0, 0.3)
        place, joined, edges = cut_into_places(traversable, doors)
        expected = _brute_force(traversable, doors)
        assert (place == expected[0]).all() and (joined == expected[1]).all() and edges == expected[2]


def test_nothing_traversable_is_no_place():
    place, joined, edges = cut_into_places(np.zeros((3, 4), dtype=bool), np.ones((3, 4), dtype=bool))
    assert (place == -1).all() and not joined.any() and edges == frozenset()
