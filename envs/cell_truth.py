"""Ground truth of a MiniGrid world at cell level, for scoring only (never given to an agent).

Computed from the full grid, MiniGrid's ``Grid.encode()``: ``(W, H, 3)`` ints indexed ``[x, y]``, each cell
``(object type, colour, state)`` (conventions in `envs.egocentric`).

- *Traversable*: the agent can stand there or open its way in without a key: empty, floor, an open door, a
  closed unlocked door. A locked door is a wall (the agent carries no key); keys, balls, boxes are obstacles;
  goal and lava end the episode, so no path goes through them.
- *Reachable*: the traversable cells connected to the start (4-neighbours), and the goal cells next to them
  (they can be seen and walked into). Coverage is the share of these that the agent has seen.
- *Doorways*: reachable door cells, and openings: a traversable cell with non-traversable cells on both sides
  along one axis and traversable ones on both sides along the other (a gap one cell wide in a wall).
- *Rooms*: the 4-connected components of the reachable cells that are not doorways. A group of adjacent
  doorways that touches one room only is part of that room; one that touches several joins each pair of them
  (a true edge of the room graph).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from aifgraph.envs.egocentric import DOOR, GOAL, openable, standable

_FOUR_NEIGHBOURS = ndimage.generate_binary_structure(2, 1)


@dataclass(frozen=True, eq=False)
class CellTruth:
    """The true cells, rooms and doors of one MiniGrid layout (module docstring).

    Attributes:
        reachable: ``(W, H)`` bools, indexed ``[x, y]``.
        room: ``(W, H)`` ints, the room of each room cell (``0 .. n_rooms - 1``), -1 elsewhere (walls,
            doorways between rooms, cells out of reach).
        doorways: ``(W, H)`` bools, the doorway cells that join two rooms or more.
        room_edges: pairs ``(a, b)``, ``a < b``, of rooms joined by a doorway.
        start: ``(x, y)`` the agent started from.
    """

    reachable: np.ndarray
    room: np.ndarray
    doorways: np.ndarray
    room_edges: frozenset[tuple[int, int]]
    start: tuple[int, int]

    @property
    def n_reachable(self) -> int:
        return int(self.reachable.sum())

    @property
    def n_rooms(self) -> int:
        return int(self.room.max()) + 1

    def coverage(self, seen: np.ndarray) -> float:
        """The share of reachable cells that ``seen`` (``(W, H)`` bools) marks."""
        return float((seen & self.reachable).sum()) / self.n_reachable


def cell_truth(grid: np.ndarray, start: tuple[int, int]) -> CellTruth:
    """The :class:`CellTruth` of an encoded grid ``(W, H, 3)`` with the agent starting at ``start = (x, y)``.

    Raises:
        ValueError: ``grid`` is not ``(W, H, 3)``, or ``start`` is not a traversable cell of it.
    """
    grid = np.asarray(grid)
    if grid.ndim != 3 or grid.shape[2] != 3:
        raise ValueError(f"grid must be an encoded MiniGrid grid (W, H, 3), got shape {grid.shape}")
    x, y = int(start[0]), int(start[1])
    traversable = standable(grid) | openable(grid)
    if not (0 <= x < grid.shape[0] and 0 <= y < grid.shape[1]) or not traversable[x, y]:
        raise ValueError(f"start {start} is not a cell the agent can stand on in the {grid.shape[:2]} grid")
    components, _ = ndimage.label(traversable, structure=_FOUR_NEIGHBOURS)
    reached = components == components[x, y]
    goal_next = (grid[..., 0] == GOAL) & ndimage.binary_dilation(reached, structure=_FOUR_NEIGHBOURS)
    reachable = reached | goal_next
    doorway = reached & ((grid[..., 0] == DOOR) | _openings(traversable))
    rooms, _ = ndimage.label(reachable & ~doorway, structure=_FOUR_NEIGHBOURS)
    room = rooms - 1
    groups, n_groups = ndimage.label(doorway, structure=_FOUR_NEIGHBOURS)
    edges, joining = set(), np.zeros_like(doorway)
    for group in range(1, n_groups + 1):
        cells = groups == group
        touched = sorted({int(r) for r in room[ndimage.binary_dilation(cells, structure=_FOUR_NEIGHBOURS)]} - {-1})
        if len(touched) == 1:
            room[cells] = touched[0]
        else:
            joining |= cells
            edges.update((a, b) for i, a in enumerate(touched) for b in touched[i + 1:])
    return CellTruth(reachable=reachable, room=room, doorways=joining, room_edges=frozenset(edges), start=(x, y))


def _openings(traversable: np.ndarray) -> np.ndarray:
    """Traversable cells walled on both sides along one axis and open on both sides along the other."""
    padded = np.pad(traversable, 1, constant_values=False)
    west, east = padded[:-2, 1:-1], padded[2:, 1:-1]
    north, south = padded[1:-1, :-2], padded[1:-1, 2:]
    across_x = ~west & ~east & north & south
    across_y = ~north & ~south & west & east
    return traversable & (across_x | across_y)
