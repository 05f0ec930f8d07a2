"""The oracle of the paper's figures: the fewest moves that visit every room from a start.

A walk starts in ``start`` (visited at step 0) and counts one per move; STAY and bumping into a wall never help.
A walk visiting all ``n`` rooms makes ``n - 1`` moves into new rooms; every other move re-enters a visited room
and is *wasted*. Minimising moves is minimising waste.

- Worlds of at most ``exact_limit`` rooms (default `EXACT_ROOM_LIMIT`): the exact minimum, by a search over the
  states (room, set of visited rooms) ordered by waste (a 0-1 breadth-first search, vectorised with numpy over
  bitmask states), pruned by the lower bound below and repeated with a growing waste budget until a walk fits.
- Larger worlds: the lower bound at the start and the best walk a heuristic finds; the result is exact only
  when they meet.

Lower bound on the moves still needed from room j with unvisited rooms U (door-graph distances d):
    max( farthest(j, U),  nearest(j, U) + |U| - 1 + sum(b) - max(b),  2 |U_other| - 1,  2 |U_same| )
The last two are parity: a door joins cells of opposite checkerboard colour ``(row + col) % 2``, so odd-numbered
moves land on the other colour than j's (``U_other``) and even-numbered ones on j's colour (``U_same``).
``b`` has one entry per unvisited leaf (a room with one door): ``min(k, d(j, leaf))``, where ``k`` counts the
rooms of the leaf's dead end (the leaf and the chain of two-door rooms behind it). Every such leaf but the last
one visited forces that many moves back through visited rooms, distinct from the ``nearest + |U| - 1`` moves
that reach the first new room and enter each of the others.

Upper bound: a greedy walk to the nearest unvisited room, then 2-opt on the order of first visits (the walk
between consecutive first visits being a shortest path), for worlds of at most `TWO_OPT_ROOM_LIMIT` rooms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from aifgraph.envs.world import MOVES, Cell, World

EXACT_ROOM_LIMIT = 24
"""Largest world (in rooms) searched exactly by default; such searches take well under a second."""
MAX_EXACT_ROOMS = 57
"""Hard limit of the exact search: a state (visited bitmask, room) is packed in one int64."""
TWO_OPT_ROOM_LIMIT = 2500
"""Largest world whose heuristic walk is improved by 2-opt (it needs the ``n_rooms**2`` distance matrix)."""

_ROOM_BITS = 6  # bits of a packed state holding the room index (MAX_EXACT_ROOMS + _ROOM_BITS <= 63)
_POPCOUNT_16 = np.array([bin(i).count("1") for i in range(1 << 16)], dtype=np.int64)


@dataclass(frozen=True)
class OracleResult:
    """Fewest moves to visit every room.

    Attributes:
        value: the exact minimum when ``exact``; otherwise the length of the best walk found (``upper_bound``).
        exact: whether ``value`` is proved minimal (then ``lower_bound == value == upper_bound``).
        lower_bound, upper_bound: no walk is shorter than ``lower_bound``; a walk of ``upper_bound`` moves exists.
    """

    value: int
    exact: bool
    lower_bound: int
    upper_bound: int


def oracle(world: World, start: Cell, *, exact_limit: int = EXACT_ROOM_LIMIT) -> OracleResult:
    """Fewest moves that visit every room of ``world`` from the room ``start`` (a ``(row, col)`` cell).

    ``exact_limit``: search exactly when ``world.n_rooms <= exact_limit`` (at most `MAX_EXACT_ROOMS`; the cost
    of the search grows quickly beyond a few dozen rooms); otherwise return bounds.
    """
    if not isinstance(world, World):
        raise TypeError(f"world must be a World, got {type(world).__name__}")
    if isinstance(exact_limit, bool) or not isinstance(exact_limit, int) or not 0 <= exact_limit <= MAX_EXACT_ROOMS:
        raise ValueError(f"exact_limit must be an int in 0..{MAX_EXACT_ROOMS}, got {exact_limit!r}")
    source = world.index(world.check_room(start, "start"))
    graph = _DoorGraph(world)
    lower = graph.lower_bound(source)
    upper = graph.heuristic_walk_length(source)
    if world.n_rooms <= exact_limit and lower < upper:
        value = _ExactSearch(graph).length(source, lower, upper)
        return OracleResult(value=value, exact=True, lower_bound=value, upper_bound=value)
    return OracleResult(value=upper, exact=lower == upper, lower_bound=lower, upper_bound=upper)


class _DoorGraph:
    """The rooms of a world as a graph of doors: neighbour lists, distances, dead ends, heuristic walks."""

    def __init__(self, world: World) -> None:
        self.n = world.n_rooms
        self.neighbours = [sorted({int(j) for j in world.successors[i, list(MOVES)]} - {i}) for i in range(self.n)]
        source = [i for i in range(self.n) for _ in self.neighbours[i]]
        target = [j for i in range(self.n) for j in self.neighbours[i]]
        self.adjacency = coo_matrix((np.ones(len(source)), (source, target)), shape=(self.n, self.n)).tocsr()
        leaves = [i for i in range(self.n) if len(self.neighbours[i]) == 1]
        self.leaves = np.array(leaves, dtype=np.int64)
        self.dead_end_lengths = np.array([self._dead_end_length(leaf) for leaf in leaves], dtype=np.int64)
        self.parity = np.array([(row + col) % 2 for row, col in world.rooms], dtype=np.int64)

    def distances(self, room: int | None = None) -> np.ndarray:
        """Door distances: from ``room`` to every room, ``(n,)``; or between all rooms, ``(n, n)``."""
        found = shortest_path(self.adjacency, unweighted=True, directed=False, indices=room)
        return found.astype(np.int64)

    def lower_bound(self, source: int) -> int:
        """The module's lower bound at the start: U = every room but ``source``."""
        if self.n == 1:
            return 0
        distance = self.distances(source)
        unvisited_leaf = self.leaves != source
        backtracks = np.minimum(self.dead_end_lengths, distance[self.leaves])[unvisited_leaf]
        wasted = int(backtracks.sum() - backtracks.max()) if backtracks.size else 0
        same = int((self.parity == self.parity[source]).sum()) - 1
        other = self.n - 1 - same
        return max(int(distance.max()), self.n - 1 + wasted, 2 * other - 1, 2 * same)

    def heuristic_walk_length(self, source: int) -> int:
        """Length of a greedy nearest-unvisited walk from ``source``, improved by 2-opt when the world is small
        enough for a distance matrix."""
        order, length = self._greedy_order(source)
        if self.n > TWO_OPT_ROOM_LIMIT or self.n < 4:
            return length
        return min(length, _two_opt_length(order, self.distances()))

    def _dead_end_length(self, leaf: int) -> int:
        """Rooms in the dead end of ``leaf``: the leaf and the chain of two-door rooms behind it, up to but not
        including the first room with three or more doors (the whole world when it is a corridor)."""
        length, previous, room = 1, leaf, self.neighbours[leaf][0]
        while len(self.neighbours[room]) == 2:
            length += 1
            previous, room = room, next(j for j in self.neighbours[room] if j != previous)
        return length + (len(self.neighbours[room]) == 1)

    def _greedy_order(self, source: int) -> tuple[list[int], int]:
        visited = np.zeros(self.n, dtype=bool)
        visited[source] = True
        order, length, room = [source], 0, source
        for _ in range(self.n - 1):
            room, steps = self._nearest_unvisited(room, visited)
            visited[room] = True
            order.append(room)
            length += steps
        return order, length

    def _nearest_unvisited(self, room: int, visited: np.ndarray) -> tuple[int, int]:
        """Breadth-first from ``room`` to the first unvisited room (lowest index among the nearest)."""
        seen = {room}
        layer = [room]
        steps = 0
        while layer:
            fresh = [i for i in layer if not visited[i]]
            if fresh:
                return min(fresh), steps
            steps += 1
            nxt = []
            for i in layer:
                for j in self.neighbours[i]:
                    if j not in seen:
                        seen.add(j)
                        nxt.append(j)
            layer = nxt
        raise AssertionError("every room is visited")


def _two_opt_length(order: list[int], distance: np.ndarray) -> int:
    """Length of ``order`` (an open path, first element fixed) after 2-opt segment reversals until none helps."""
    path = np.array(order)
    n = len(path)
    improved = True
    while improved:
        improved = False
        for i in range(1, n - 1):
            before, first = path[i - 1], path[i]
            ends = path[i + 1 :]
            after = np.append(path[i + 2 :], -1)
            removed = distance[before, first] + np.where(after >= 0, distance[ends, after], 0)
            added = distance[before, ends] + np.where(after >= 0, distance[first, after], 0)
            gain = removed - added
            j = int(np.argmax(gain))
            if gain[j] > 0:
                path[i : i + j + 2] = path[i : i + j + 2][::-1]
                improved = True
    return int(distance[path[:-1], path[1:]].sum())


class _ExactSearch:
    """A* over the states (room, visited set), packed as ``visited << _ROOM_BITS | room`` in numpy arrays."""

    def __init__(self, graph: _DoorGraph) -> None:
        n = graph.n
        self.n = n
        self.full = np.int64((1 << n) - 1)
        self.neighbours = np.full((n, len(MOVES)), -1, dtype=np.int64)
        for i, row in enumerate(graph.neighbours):
            self.neighbours[i, : len(row)] = row
        self.distance = graph.distances()
        eccentricity = self.distance.max()
        bits = np.left_shift(np.int64(1), np.arange(n, dtype=np.int64))
        # rings[j, t]: bitmask of the rooms at distance exactly t from room j
        self.rings = np.zeros((n, eccentricity + 1), dtype=np.int64)
        for t in range(eccentricity + 1):
            self.rings[:, t] = np.where(self.distance == t, bits[None, :], 0).sum(axis=1)
        self.leaves = graph.leaves
        self.leaf_backtracks = np.minimum(graph.dead_end_lengths[None, :], self.distance[:, graph.leaves])
        odd = np.int64(bits[graph.parity == 1].sum())
        # other_colour[j]: bitmask of the rooms whose checkerboard colour differs from room j's
        self.other_colour = np.where(graph.parity == 1, self.full ^ odd, odd)

    def length(self, source: int, lower: int, upper: int) -> int:
        """The fewest moves from room ``source``; ``lower`` bounds it below, ``upper`` is a known walk's length.

        A* on waste: a state's priority is ``f = waste + bound on further waste`` (never below its parent's f,
        since the bound is admissible but not always consistent). Priorities ``f`` are processed in increasing
        order; the first state that has visited every room, popped at priority ``f``, has exactly ``f`` wasted
        moves, and no walk wastes fewer. States whose ``f`` reaches the known walk's waste are dropped.
        """
        lowest, known = lower - (self.n - 1), upper - (self.n - 1)
        rooms = np.array([source], dtype=np.int64)
        visited = np.left_shift(np.int64(1), rooms)
        waste = np.zeros(1, dtype=np.int64)
        buckets: dict[int, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {lowest: [(rooms, visited, waste)]}
        seen, seen_waste = self._packed(rooms, visited), waste.copy()
        for f in range(lowest, known):
            if f not in buckets:
                continue
            rooms, visited, waste = (np.concatenate(parts) for parts in zip(*buckets.pop(f)))
            current = waste == seen_waste[np.searchsorted(seen, self._packed(rooms, visited))]
            rooms, visited, waste = rooms[current], visited[current], waste[current]
            while rooms.size:
                if (visited == self.full).any():
                    return self.n - 1 + f
                rooms, visited, waste = self._successors(rooms, visited, waste)
                rooms, visited, waste, seen, seen_waste = self._improved(rooms, visited, waste, seen, seen_waste)
                priority = np.maximum(f, waste + self._waste_bound(rooms, visited))
                for later in np.unique(priority[(priority > f) & (priority < known)]):
                    chosen = priority == later
                    buckets.setdefault(int(later), []).append((rooms[chosen], visited[chosen], waste[chosen]))
                now = priority == f
                rooms, visited, waste = rooms[now], visited[now], waste[now]
        return upper

    def _successors(
        self, rooms: np.ndarray, visited: np.ndarray, waste: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every state one move away (through a door); a move into an already visited room adds one waste."""
        targets = self.neighbours[rooms]
        exists = targets >= 0
        bit = np.left_shift(np.int64(1), np.where(exists, targets, 0))
        wasted = (visited[:, None] & bit) != 0
        return targets[exists], (visited[:, None] | bit)[exists], (waste[:, None] + wasted)[exists]

    def _improved(
        self, rooms: np.ndarray, visited: np.ndarray, waste: np.ndarray, seen: np.ndarray, seen_waste: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The states reached for the first time or with less waste than before (each once, least waste), and
        ``seen`` (sorted packed states) with ``seen_waste`` (their least waste so far) updated."""
        packed = self._packed(rooms, visited)
        order = np.lexsort((waste, packed))
        packed, waste = packed[order], waste[order]
        first = np.concatenate((np.ones(min(1, packed.size), dtype=bool), packed[1:] != packed[:-1]))
        packed, waste = packed[first], waste[first]
        position = np.searchsorted(seen, packed)
        known = seen[np.minimum(position, seen.size - 1)] == packed
        better = known & (waste < seen_waste[np.minimum(position, seen.size - 1)])
        seen_waste[position[better]] = waste[better]
        new = ~known
        seen = np.insert(seen, position[new], packed[new])
        seen_waste = np.insert(seen_waste, position[new], waste[new])
        keep = better | new
        packed, waste = packed[keep], waste[keep]
        return packed & ((1 << _ROOM_BITS) - 1), packed >> _ROOM_BITS, waste, seen, seen_waste

    def _waste_bound(self, rooms: np.ndarray, visited: np.ndarray) -> np.ndarray:
        """Lower bound (module docstring) on the further moves, minus the ``|U|`` moves into new rooms."""
        unvisited = self.full ^ visited
        hit = (self.rings[rooms] & unvisited[:, None]) != 0
        nearest = hit.argmax(axis=1)
        farthest = hit.shape[1] - 1 - hit[:, ::-1].argmax(axis=1)
        size = _popcount(unvisited)
        backtracks = self.leaf_backtracks[rooms] * ((unvisited[:, None] >> self.leaves[None, :]) & 1)
        wasted = backtracks.sum(axis=1) - backtracks.max(axis=1, initial=0)
        other = _popcount(unvisited & self.other_colour[rooms])
        same = size - other
        bound = np.maximum.reduce([farthest - size, nearest - 1 + wasted, other - same - 1, same - other])
        return np.where(size > 0, bound, 0)

    @staticmethod
    def _packed(rooms: np.ndarray, visited: np.ndarray) -> np.ndarray:
        return (visited << _ROOM_BITS) | rooms


def _popcount(values: np.ndarray) -> np.ndarray:
    """Number of set bits of each non-negative int64."""
    count = np.zeros(values.shape, dtype=np.int64)
    for shift in range(0, 64, 16):
        count += _POPCOUNT_16[(values >> shift) & 0xFFFF]
    return count
