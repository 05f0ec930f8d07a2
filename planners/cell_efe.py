"""Exploring cells by expected free energy: go where a view would show the most cells not seen yet, soonest.

For an agent whose map is exact (deterministic moves and views), the expected free energy of the policy "go to
pose p by a shortest path, then look" is its negative epistemic value: the information the view from ``p``
would bring, ``revealed(p) * H_cell`` nats (each cell never seen holds the entropy ``H_cell`` of the prior over
what it is, and a view settles it), discounted by ``discount ** d(p)`` for the ``d(p)`` moves it takes to get
there. :class:`InformationGainExplorer` takes the first move of the policy of least expected free energy among
every pose reachable on the cells known to be passable (breadth-first over poses, `models.cells.PoseGraph`),
ties drawn with the generator; None when no pose would reveal anything.

``revealed`` is the optimistic count of `models.cells.visibility`: cells never seen are taken as transparent.
"""

from __future__ import annotations

import numpy as np

from aifgraph.envs.egocentric import FORWARD, HEADING_VECTORS, TOGGLE, openable
from aifgraph.models.cells import MINIGRID_ACTION, CellMap, PoseGraph, revealed

DISCOUNT = 0.9
"""The default discount of a view's epistemic value per move needed to reach it."""


def reachable_poses(graph: PoseGraph, start: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(states, depth, first)``: every state reachable from ``start`` (``start`` first), the moves to it, and
    the first move of a shortest path to it (the first found, in the graph's move order; -1 for ``start``)."""
    depth = np.full(graph.num_states, -1, dtype=np.int64)
    first = np.full(graph.num_states, -1, dtype=np.int64)
    depth[start] = 0
    layer, order = np.array([start]), [np.array([start])]
    moves = np.asarray(graph.moves, dtype=np.int64)
    level = 0
    while layer.size:
        successors = graph.successors(layer)
        prev, column = np.nonzero(successors >= 0)
        nxt = successors[prev, column]
        fresh = depth[nxt] < 0
        prev, column, nxt = prev[fresh], column[fresh], nxt[fresh]
        nxt, pick = np.unique(nxt, return_index=True)
        level += 1
        depth[nxt] = level
        first[nxt] = moves[column[pick]] if level == 1 else first[layer[prev[pick]]]
        order.append(nxt)
        layer = nxt
    states = np.concatenate(order)
    return states, depth[states], first[states]


class InformationGainExplorer:
    """The motion level's choice by expected free energy over the cells not seen yet (module docstring).

    Args:
        discount: the factor in (0, 1] per move applied to a view's epistemic value.
    """

    name = "efe"

    def __init__(self, discount: float = DISCOUNT) -> None:
        if not 0 < discount <= 1:
            raise ValueError(f"discount must be in (0, 1], got {discount!r}")
        self.discount = float(discount)
        self._target: tuple[int, int, int] | None = None

    def values(self, cell_map: CellMap) -> tuple[PoseGraph, np.ndarray, np.ndarray, np.ndarray]:
        """``(graph, states, first, value)``: the reachable pose states, the first move toward each and the
        discounted count of cells each view would reveal (the expected free energy's negative, in cells)."""
        graph = PoseGraph(cell_map, np.zeros((*cell_map.shape, 4), dtype=bool))
        states, depth, first = reachable_poses(graph, graph.state(*cell_map.canvas_pose))
        cell, heading = np.divmod(states, 4)
        poses = np.stack([cell // graph.height, cell % graph.height, heading], axis=1)
        ahead_closed = openable(cell_map.code[np.clip(poses[:, 0] + HEADING_VECTORS[poses[:, 2], 0], 0, graph.width - 1),
                                               np.clip(poses[:, 1] + HEADING_VECTORS[poses[:, 2], 1], 0, graph.height - 1)])
        depth = depth + ahead_closed  # a closed door ahead is opened first: one move more
        return graph, states, first, revealed(cell_map, poses, doors_opened=True) * self.discount ** depth

    def choose(self, cell_map: CellMap, rng: np.random.Generator) -> int | None:
        graph, states, first, value = self.values(cell_map)
        index = None
        if self._target is not None:  # keep to the chosen view while it still has something to show
            x, y, heading = self._target
            i, j = cell_map.canvas_cell(x, y)
            if 0 <= i < graph.width and 0 <= j < graph.height:
                found = np.flatnonzero(states == graph.state(i, j, heading))
                if found.size and value[found[0]] > 0:
                    index = int(found[0])
        if index is None:
            if value.max() <= 0:
                self._target = None
                return None
            best = np.flatnonzero(value == value.max())
            index = int(best[0] if best.size == 1 else best[rng.integers(best.size)])
            i, j, heading = graph.pose(states[index])
            self._target = (i - cell_map.origin[0], j - cell_map.origin[1], heading)
        if first[index] < 0:  # the view is behind the closed door ahead
            self._target = None
            return TOGGLE
        action = MINIGRID_ACTION[first[index]]
        return TOGGLE if action == FORWARD and openable(cell_map.ahead()) else action
