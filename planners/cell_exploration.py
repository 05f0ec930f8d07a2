"""The classical ways to explore a grid from an egocentric view, as baselines: each picks MiniGrid's next action
from a :class:`models.cells.CellMap`, or None when it has nothing left to explore.

- :class:`NearestFrontier` (Yamauchi 1997, the robotics standard): the shortest path on the cells known to be
  passable to the nearest frontier pose (a passable cell facing an unseen one,
  :meth:`CellMap.frontier_poses`), by breadth-first search over poses (`planners.frontier`); ties between
  equally near frontier poses drawn with the generator. None when no frontier is reachable.
- :class:`NoveltyWalker` (count-based exploration): the move whose next pose has been visited least; ties
  drawn. Never None.
- :class:`RandomWalk`: a move drawn uniformly. Never None.

All three open a closed door ahead (``toggle``) instead of walking into it, and never step onto a goal or lava
(either ends the episode).
"""

from __future__ import annotations

import numpy as np

from aifgraph.envs.egocentric import FORWARD, HEADING_VECTORS, LEFT, RIGHT, openable, standable
from aifgraph.models.cells import MINIGRID_ACTION, CellMap, PoseGraph, through_doors

from .frontier import FrontierPlanner


class NearestFrontier:
    """Yamauchi's nearest-frontier exploration (module docstring)."""

    name = "frontier"

    def __init__(self) -> None:
        self._search = FrontierPlanner()

    def choose(self, cell_map: CellMap, rng: np.random.Generator) -> int | None:
        graph = PoseGraph(cell_map, cell_map.frontier_poses())
        start = graph.state(*cell_map.canvas_pose)
        plan = self._search.plan(graph, start, np.ones(graph.num_actions, dtype=bool), rng)
        if plan is None:
            return None
        return through_doors(cell_map, MINIGRID_ACTION[plan.action])


class NoveltyWalker:
    """Count-based exploration over poses (module docstring)."""

    name = "novelty"

    def choose(self, cell_map: CellMap, rng: np.random.Generator) -> int:
        i, j, heading = cell_map.canvas_pose
        counts = [cell_map.visits[i, j, (heading - 1) % 4], cell_map.visits[i, j, (heading + 1) % 4]]
        actions = [LEFT, RIGHT]
        ahead = cell_map.ahead()
        if standable(ahead) or openable(ahead):
            di, dj = HEADING_VECTORS[heading]
            counts.append(cell_map.visits[i + di, j + dj, heading])
            actions.append(FORWARD)
        counts = np.asarray(counts)
        least = np.flatnonzero(counts == counts.min())
        action = actions[int(least[0] if least.size == 1 else least[rng.integers(least.size)])]
        return through_doors(cell_map, action)


class RandomWalk:
    """A uniformly random move (module docstring)."""

    name = "random"

    def choose(self, cell_map: CellMap, rng: np.random.Generator) -> int:
        ahead = cell_map.ahead()
        actions = [LEFT, RIGHT] + ([FORWARD] if standable(ahead) or openable(ahead) else [])
        return through_doors(cell_map, actions[int(rng.integers(len(actions)))])
