"""The motion level's choice by expected free energy: of the nearest views onto cells never seen, the one that
would show the most.

For an agent whose map is exact (deterministic moves and views), the expected free energy of the policy "go to
pose p by a shortest path, then look" is its negative epistemic value: the information the view from ``p``
would bring, ``revealed(p)`` cells (`models.cells.visibility`, on the optimistic view of the map) each settling
the entropy of the prior over what the cell holds. The candidate poses are the frontier poses (a passable
cell facing one never seen, `models.cells.CellMap.frontier_poses`): a pose that only turns the head toward a
few unseen cells at the side of a view is not one, which keeps the agent from spending its moves on turns.

:class:`NearestViewExplorer` takes, among the frontier poses nearest in moves (breadth-first over poses,
`models.cells.PoseGraph`), the one of least expected free energy (ties drawn with the generator), and keeps
to it while it is still a frontier pose; None when no frontier pose is reachable. The place level may narrow
the candidates (``targets``). With the view's value left
out (``epistemic=False``) it is nearest-frontier exploration with a kept target.
"""

from __future__ import annotations

import numpy as np

from aifgraph.models.cells import MINIGRID_ACTION, CellMap, PoseGraph, revealed, through_doors


def reachable_poses(graph: PoseGraph, start: int, until: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(states, depth, first)``: the states reachable from ``start`` (``start`` first) in breadth-first order,
    the moves to each, and the first move of a shortest path to it (the first found, in the graph's move order;
    -1 for ``start``). With ``until`` (``(num_states,)`` bools) the search stops after the first layer beyond
    ``start`` that holds one of them."""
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
        if until is not None and until[nxt].any():
            break
    states = np.concatenate(order)
    return states, depth[states], first[states]


class NearestViewExplorer:
    """The motion level's choice (module docstring).

    Args:
        epistemic: rank the nearest frontier poses by the cells their view would reveal (else all are equal).
    """

    def __init__(self, epistemic: bool = True) -> None:
        self.epistemic = bool(epistemic)
        self._target: tuple[int, int, int] | None = None

    def choose(self, cell_map: CellMap, rng: np.random.Generator, targets: np.ndarray | None = None) -> int | None:
        """MiniGrid's next action toward the chosen view, or None when none is reachable; ``targets``
        (``(W, H, 4)`` bools on the canvas) are the candidate poses in place of the frontier poses (the place
        level narrows them to a place, or to the doorway of an exit)."""
        frontier = cell_map.frontier_poses() if targets is None else np.asarray(targets, dtype=bool)
        graph = PoseGraph(cell_map, frontier)
        start = graph.state(*cell_map.canvas_pose)
        kept = self._kept(cell_map, graph, frontier, start)
        if kept is not None:  # keep to the target while it is still a frontier pose and can be reached
            until = np.zeros(graph.num_states, dtype=bool)
            until[kept] = True
            states, _, first = reachable_poses(graph, start, until)
            found = np.flatnonzero(states == kept)
            if found.size:
                return through_doors(cell_map, MINIGRID_ACTION[first[found[0]]])
        states, depth, first = reachable_poses(graph, start, frontier.reshape(-1))
        targets = frontier.reshape(-1)[states]
        if not targets.any():
            self._target = None
            return None
        nearest = np.flatnonzero(targets)  # the search stopped at the nearest layer that holds any
        value = np.zeros(nearest.size)
        if self.epistemic:
            cell, heading = np.divmod(states[nearest], 4)
            poses = np.stack([cell // graph.height, cell % graph.height, heading], axis=1)
            value = revealed(cell_map, poses, doors_opened=True).astype(float)
        best = nearest[value == value.max()]
        index = int(best[0] if best.size == 1 else best[rng.integers(best.size)])
        i, j, heading = graph.pose(states[index])
        self._target = (i - cell_map.origin[0], j - cell_map.origin[1], heading)
        return through_doors(cell_map, MINIGRID_ACTION[first[index]])

    def _kept(self, cell_map: CellMap, graph: PoseGraph, frontier: np.ndarray, start: int) -> int | None:
        """The state of the target kept from an earlier step, while it is still a frontier pose other than the
        pose itself."""
        if self._target is None:
            return None
        x, y, heading = self._target
        i, j = cell_map.canvas_cell(x, y)
        if not (0 <= i < graph.width and 0 <= j < graph.height and frontier[i, j, heading]):
            return None
        state = graph.state(i, j, heading)
        return state if state != start else None
