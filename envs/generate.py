"""Seeded random worlds: a connected region of rooms grown in a grid, random colours, optional extra walls.

A random world can also be named by a spec, ``random:ROWSxCOLS:COLOURS:SEED`` (:data:`RANDOM_SPEC`, e.g.
``random:200x200:16:0`` for ``random_world(200, 200, 16, seed=0)``): :func:`random_world_of_spec`.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree

from aifgraph.envs.world import VOID, World

RANDOM_SPEC = "random:ROWSxCOLS:COLOURS:SEED"
"""The form of a random world's spec (no void, no extra walls)."""


def random_world(
    rows: int,
    cols: int,
    n_colours: int,
    *,
    void_fraction: float = 0.0,
    extra_walls: int = 0,
    seed: int | np.random.Generator | None = None,
) -> World:
    """A random connected world of ``rows x cols`` cells.

    Args:
        rows, cols: grid size, each >= 1.
        n_colours: number of floor colours, 1 ..= number of rooms; every colour ``0 .. n_colours - 1`` is used
            at least once, the rest drawn uniformly (fewer colours than rooms = aliasing).
        void_fraction: share of the cells that are void, in [0, 1); the number of rooms is
            ``rows * cols - round(void_fraction * rows * cols)`` (at least 1). The rooms are one region grown
            from a random cell by adding random cells next to it, so they are always connected.
        extra_walls: number of doors between adjacent rooms to wall up. Walls are chosen off a random spanning
            tree of the doors, so the world stays connected; at most ``doors - (rooms - 1)``.
        seed: an int or a ``numpy.random.Generator``; None draws fresh entropy. No global RNG is used.

    Cost is linear in the number of cells (a 100x100 world takes well under a second).
    """
    for argument, value in (("rows", rows), ("cols", cols)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{argument} must be an int >= 1, got {value!r}")
    if not (isinstance(void_fraction, (int, float)) and 0.0 <= void_fraction < 1.0):
        raise ValueError(f"void_fraction must be a number in [0, 1), got {void_fraction!r}")
    n_cells = int(rows) * int(cols)
    n_rooms = max(1, n_cells - round(void_fraction * n_cells))
    if isinstance(n_colours, bool) or not isinstance(n_colours, (int, np.integer)) or not 1 <= n_colours <= n_rooms:
        raise ValueError(f"n_colours must be an int in 1..{n_rooms} (the number of rooms), got {n_colours!r}")
    if isinstance(extra_walls, bool) or not isinstance(extra_walls, (int, np.integer)) or extra_walls < 0:
        raise ValueError(f"extra_walls must be an int >= 0, got {extra_walls!r}")
    rng = np.random.default_rng(seed)

    is_room = _grown_region(int(rows), int(cols), n_rooms, rng)
    colours = np.full((rows, cols), VOID, dtype=np.int64)
    palette = np.concatenate([np.arange(n_colours), rng.integers(0, n_colours, n_rooms - n_colours)])
    colours[is_room] = rng.permutation(palette)

    doors = _doors(is_room)
    max_walls = len(doors) - (n_rooms - 1)
    if extra_walls > max_walls:
        raise ValueError(
            f"extra_walls must be at most {max_walls} for this world ({len(doors)} doors, {n_rooms} rooms), "
            f"got {extra_walls}"
        )
    walls = _walls_off_a_spanning_tree(doors, is_room, int(extra_walls), rng)
    return World(colours, frozenset(walls), name=f"random_{rows}x{cols}")


def _grown_region(rows: int, cols: int, n_rooms: int, rng: np.random.Generator) -> np.ndarray:
    """``(rows, cols)`` bools: ``n_rooms`` cells forming one 4-connected region, grown from a random cell by
    repeatedly adding a uniformly chosen cell of its frontier."""
    n_cells = rows * cols
    if n_rooms == n_cells:
        return np.ones((rows, cols), dtype=bool)
    in_region = np.zeros(n_cells, dtype=bool)
    on_frontier = np.zeros(n_cells, dtype=bool)
    frontier = [int(rng.integers(n_cells))]
    on_frontier[frontier[0]] = True
    draws = rng.random(n_rooms)
    for draw in draws:
        k = int(draw * len(frontier))
        cell = frontier[k]
        frontier[k] = frontier[-1]
        frontier.pop()
        in_region[cell] = True
        r, c = divmod(cell, cols)
        for nr, nc in ((r, c - 1), (r, c + 1), (r - 1, c), (r + 1, c)):
            if 0 <= nr < rows and 0 <= nc < cols:
                neighbour = nr * cols + nc
                if not in_region[neighbour] and not on_frontier[neighbour]:
                    on_frontier[neighbour] = True
                    frontier.append(neighbour)
    return in_region.reshape(rows, cols)


def _doors(is_room: np.ndarray) -> np.ndarray:
    """``(n_doors, 2)`` flat cell indices of every pair of horizontally or vertically adjacent rooms."""
    rows, cols = is_room.shape
    flat = np.arange(rows * cols).reshape(rows, cols)
    horizontal = is_room[:, :-1] & is_room[:, 1:]
    vertical = is_room[:-1, :] & is_room[1:, :]
    pairs = [
        np.stack([flat[:, :-1][horizontal], flat[:, 1:][horizontal]], axis=1),
        np.stack([flat[:-1, :][vertical], flat[1:, :][vertical]], axis=1),
    ]
    return np.concatenate(pairs)


def _walls_off_a_spanning_tree(
    doors: np.ndarray, is_room: np.ndarray, n_walls: int, rng: np.random.Generator
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``n_walls`` doors chosen uniformly among those outside a random spanning tree of the doors."""
    if n_walls == 0:
        return []
    n_cells = is_room.size
    weights = 1.0 + rng.random(len(doors))
    graph = coo_matrix((weights, (doors[:, 0], doors[:, 1])), shape=(n_cells, n_cells))
    tree = minimum_spanning_tree(graph).tocoo()
    in_tree = {(int(a), int(b)) for a, b in zip(tree.row, tree.col)}
    spare = [k for k, (a, b) in enumerate(doors.tolist()) if (a, b) not in in_tree and (b, a) not in in_tree]
    chosen = rng.choice(spare, size=n_walls, replace=False)
    cols = is_room.shape[1]
    return [(divmod(int(doors[k, 0]), cols), divmod(int(doors[k, 1]), cols)) for k in chosen]


def parse_random_spec(text: str) -> tuple[int, int, int, int]:
    """``(rows, cols, colours, seed)`` of a spec ``random:ROWSxCOLS:COLOURS:SEED`` (:data:`RANDOM_SPEC`).

    Raises:
        ValueError: not of that form, or sizes below 1, more colours than rooms, a negative seed (the message
            shows the expected form and an example).
    """
    form = f"a random world is {RANDOM_SPEC}, e.g. random:200x200:16:0"
    parts = text.split(":") if isinstance(text, str) else []
    size = parts[1].split("x") if len(parts) == 4 else []
    if len(parts) != 4 or parts[0] != "random" or len(size) != 2:
        raise ValueError(f"{form}, got {text!r}")
    try:
        rows, cols, colours, seed = (int(v) for v in (*size, parts[2], parts[3]))
    except ValueError:
        raise ValueError(f"{form} (whole numbers), got {text!r}") from None
    if rows < 1 or cols < 1:
        raise ValueError(f"{form}: ROWS and COLS must be >= 1, got {text!r}")
    if not 1 <= colours <= rows * cols:
        raise ValueError(f"{form}: COLOURS must be in 1..{rows * cols} (the rooms), got {text!r}")
    if seed < 0:
        raise ValueError(f"{form}: SEED must be >= 0, got {text!r}")
    return rows, cols, colours, seed


def random_world_of_spec(text: str) -> World:
    """The world of a spec ``random:ROWSxCOLS:COLOURS:SEED`` (:func:`parse_random_spec`), named by the spec."""
    rows, cols, colours, seed = parse_random_spec(text)
    world = random_world(rows, cols, colours, seed=seed)
    return World(world.colours, world.walls, name=text)
