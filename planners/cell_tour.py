"""Exploring cells by a tour of the frontier's places: visit every part of the frontier in the shortest order.

The frontier poses (`models.cells.CellMap.frontier_poses`: a passable cell facing one never seen) are grouped
into *places*: 8-connected groups of their cells. Distances are breadth-first over poses on the cells known to
be passable (`models.cells.PoseGraph`), from the agent and from one pose of each place (the one nearest the
agent). :class:`FrontierTour` orders the places by the shortest open tour from the agent through all of them
(exactly, by dynamic programming over subsets, for up to :data:`EXACT_TOUR_PLACES` places; else nearest
neighbour improved by 2-opt) and goes to the first place of the tour, keeping to it until it is reached or
has no frontier left. Nearest-frontier exploration is the same with the tour cut to its first place.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy import ndimage

from aifgraph.envs.egocentric import FORWARD, TOGGLE, openable
from aifgraph.models.cells import MINIGRID_ACTION, CellMap, PoseGraph

from .cell_efe import reachable_poses

EXACT_TOUR_PLACES = 9
"""Up to this many places the tour is the shortest; beyond, a 2-opt improvement of nearest neighbour."""
_EIGHT_NEIGHBOURS = np.ones((3, 3), dtype=bool)


def shortest_open_tour(start_cost: np.ndarray, cost: np.ndarray) -> list[int]:
    """The order of places ``0 .. k - 1`` of least ``start_cost[first] + sum cost[a, b]`` over consecutive
    pairs (an open tour from the agent): exact for ``k <= EXACT_TOUR_PLACES``, else 2-opt from nearest
    neighbour."""
    k = len(start_cost)
    if k <= 1:
        return list(range(k))
    if k <= EXACT_TOUR_PLACES:
        full = (1 << k) - 1
        best = np.full((1 << k, k), np.inf)
        parent = np.full((1 << k, k), -1, dtype=np.int64)
        for j in range(k):
            best[1 << j, j] = start_cost[j]
        for subset in range(1, full + 1):
            for last in range(k):
                if not subset >> last & 1 or not np.isfinite(best[subset, last]):
                    continue
                for nxt in range(k):
                    if subset >> nxt & 1:
                        continue
                    total = best[subset, last] + cost[last, nxt]
                    if total < best[subset | 1 << nxt, nxt]:
                        best[subset | 1 << nxt, nxt] = total
                        parent[subset | 1 << nxt, nxt] = last
        last, subset, order = int(np.argmin(best[full])), full, []
        while last >= 0:
            order.append(last)
            last, subset = int(parent[subset, last]), subset & ~(1 << last)
        return order[::-1]
    order, left = [int(np.argmin(start_cost))], set(range(k)) - {int(np.argmin(start_cost))}
    while left:
        nxt = min(left, key=lambda j: (cost[order[-1], j], j))
        order.append(nxt)
        left.remove(nxt)

    def length(tour):
        return start_cost[tour[0]] + sum(cost[a, b] for a, b in zip(tour, tour[1:]))

    improved = True
    while improved:
        improved = False
        for a, b in itertools.combinations(range(k), 2):
            candidate = order[:a] + order[a:b + 1][::-1] + order[b + 1:]
            if length(candidate) < length(order) - 1e-9:
                order, improved = candidate, True
    return order


class FrontierTour:
    """The place-level choice: the first place of the shortest tour of the frontier's places (module
    docstring)."""

    name = "tour"

    def __init__(self) -> None:
        self._target: tuple[int, int, int] | None = None

    def choose(self, cell_map: CellMap, rng: np.random.Generator) -> int | None:
        frontier = cell_map.frontier_poses()
        graph = PoseGraph(cell_map, frontier)
        start = graph.state(*cell_map.canvas_pose)
        states, depth, first = reachable_poses(graph, start)
        distance = np.full(graph.num_states, np.inf)
        distance[states] = depth
        targets = np.flatnonzero(frontier.reshape(-1))
        targets = targets[np.isfinite(distance[targets])]
        if not targets.size:
            self._target = None
            return None
        goal = self._kept(cell_map, graph, frontier)
        if goal is None:
            goal = self._first_of_tour(cell_map, graph, frontier, targets, distance, rng)
            i, j, heading = graph.pose(goal)
            self._target = (i - cell_map.origin[0], j - cell_map.origin[1], heading)
        step = first[np.flatnonzero(states == goal)[0]]
        action = MINIGRID_ACTION[step]
        return TOGGLE if action == FORWARD and openable(cell_map.ahead()) else action

    def _kept(self, cell_map: CellMap, graph: PoseGraph, frontier: np.ndarray) -> int | None:
        """The state of the target kept from an earlier step, while it is still a frontier pose."""
        if self._target is None:
            return None
        x, y, heading = self._target
        i, j = cell_map.canvas_cell(x, y)
        if 0 <= i < graph.width and 0 <= j < graph.height and frontier[i, j, heading]:
            state = graph.state(i, j, heading)
            return state if state != graph.state(*cell_map.canvas_pose) else None
        return None

    def _first_of_tour(self, cell_map, graph, frontier, targets, distance, rng) -> int:
        cells = frontier.any(axis=2)
        labels, count = ndimage.label(cells, structure=_EIGHT_NEIGHBOURS)
        place_of = labels.reshape(-1)[targets // 4]
        places = [targets[place_of == p] for p in range(1, count + 1)]
        places = [p for p in places if p.size]
        nearest = []
        for pts in places:
            closest = pts[distance[pts] == distance[pts].min()]
            nearest.append(int(closest[0] if closest.size == 1 else closest[rng.integers(closest.size)]))
        start_cost = np.array([distance[s] for s in nearest])
        cost = np.zeros((len(places), len(places)))
        for a, source in enumerate(nearest):
            states, depth, _ = reachable_poses(graph, source)
            from_source = np.full(graph.num_states, np.inf)
            from_source[states] = depth
            for b, pts in enumerate(places):
                cost[a, b] = from_source[pts].min() if a != b else 0.0
        order = shortest_open_tour(start_cost, cost)
        return nearest[order[0]]
