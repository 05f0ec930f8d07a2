"""Ground truth of a MiniGrid world at cell level, for scoring only (never given to an agent).

Computed from the full grid, MiniGrid's ``Grid.encode()``: ``(W, H, 3)`` ints indexed ``[x, y]``, each cell
``(object type, colour, state)`` (conventions in `envs.egocentric`).

- *Traversable*: the agent can stand there or open its way in without a key: empty, floor, an open door, a
  closed unlocked door. A locked door is a wall (the agent carries no key); keys, balls, boxes are obstacles;
  goal and lava end the episode, so no path goes through them.
- *Reachable*: the traversable cells connected to the start (4-neighbours), and the goal cells next to them
  (they can be seen and walked into). Coverage is the share of these that the agent has seen.
- *Rooms*: the reachable cells cut into places at their doors and openings (`envs.grid_regions`): the
  4-connected components between doorways; a doorway group that touches several rooms joins each pair of them
  (a true edge of the room graph).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from aifgraph.envs.egocentric import DOOR, GOAL, openable, standable
from aifgraph.envs.grid_regions import FOUR_NEIGHBOURS, cut_into_places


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
    components, _ = ndimage.label(traversable, structure=FOUR_NEIGHBOURS)
    reached = components == components[x, y]
    goal_next = (grid[..., 0] == GOAL) & ndimage.binary_dilation(reached, structure=FOUR_NEIGHBOURS)
    reachable = reached | goal_next
    room, joining, edges = cut_into_places(reachable, reached & (grid[..., 0] == DOOR))
    return CellTruth(reachable=reachable, room=room, doorways=joining, room_edges=edges, start=(x, y))
