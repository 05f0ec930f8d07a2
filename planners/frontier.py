"""Breadth-first planning on a sparse graph: the first move of a shortest path to the nearest target state.

The model is seen through :class:`SparseGraph`: for a batch of states, the state each move leads to (or -1
where the move leads nowhere known: a wall, or nothing learnt), which states are targets, and a preference
between targets. Cost is proportional to the states within the distance of the nearest target, not to the
size of the graph (beyond a few ``(num_states,)`` scratch arrays per plan).

The plan: breadth-first from ``start``, layer by layer; at the first layer holding a target, the targets of
highest preference; with ``first_move_cost`` (the cost of each first move as the caller reckons it, e.g. a
hierarchical agent's lower level: the primitive steps to each exit), those that a shortest path reaches with a
first move of least cost; among those, one drawn uniformly with the caller's generator (drawn from only where
there is a tie); the path back to ``start`` by the first parent found (moves in the graph's order; with
``first_move_cost``, the first found among the parents on paths of cheapest first move). The first
move of the path must be ``allowed``; later moves may be any of the graph's. When ``start`` is itself a target,
or no target is within ``max_steps``, or the nearest is nearer than ``min_steps``, the plan is None (the caller
decides what to do then; the generator is not drawn from).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .protocol import Path, Plan


class SparseGraph(Protocol):
    """What the breadth-first planner sees of a model (see the module docstring)."""

    num_states: int
    num_actions: int
    moves: tuple[int, ...]

    def successors(self, states: np.ndarray) -> np.ndarray:
        """``(k, len(moves))`` the state each move leads to from each of ``states`` ``(k,)``, -1 for none."""
        ...

    def is_target(self, states: np.ndarray) -> np.ndarray:
        """``(k,)`` bools."""
        ...

    def preference(self, states: np.ndarray) -> np.ndarray:
        """``(k,)`` floats for target ``states``: among the nearest targets, the highest are chosen."""
        ...


class FrontierPlanner:
    """The shortest path to the nearest most-preferred target (module docstring).

    Args:
        max_steps: the longest path tried (>= 1), or None for no limit.
        min_steps: the shortest path planned (>= 1): when a target is nearer, there is no plan.
    """

    def __init__(self, max_steps: int | None = None, min_steps: int = 1):
        if isinstance(min_steps, bool) or not isinstance(min_steps, (int, np.integer)) or min_steps < 1:
            raise ValueError(f"min_steps must be an int >= 1, got {min_steps!r}")
        self.min_steps = int(min_steps)
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer))
                                      or max_steps < 1):
            raise ValueError(f"max_steps must be None or an int >= 1, got {max_steps!r}")
        self.max_steps = max_steps

    def plan(self, graph: SparseGraph, start: int, allowed: np.ndarray, rng: np.random.Generator,
             first_move_cost: np.ndarray | None = None) -> Plan | None:
        """The :class:`Plan` of the first move toward the nearest target from ``start``, or None.

        Args:
            start: the state the agent is in.
            allowed: ``(num_actions,)`` bools, the actions allowed as the first move.
            first_move_cost: ``(num_actions,)`` floats >= 0 (``inf`` allowed), or None: among the nearest
                most-preferred targets, those reached by a first move of least cost are chosen from.
        """
        allowed = np.asarray(allowed, dtype=bool)
        if allowed.shape != (graph.num_actions,):
            raise ValueError(f"allowed must have shape ({graph.num_actions},), got {allowed.shape}")
        if first_move_cost is not None:
            first_move_cost = np.asarray(first_move_cost, dtype=float)
            if first_move_cost.shape != (graph.num_actions,) or np.isnan(first_move_cost).any() \
                    or (first_move_cost < 0).any():
                raise ValueError(f"first_move_cost must be ({graph.num_actions},) floats >= 0 (inf allowed, no "
                                 f"NaN), got {first_move_cost!r}")
        if not 0 <= int(start) < graph.num_states:
            raise ValueError(f"start must be a state in [0, {graph.num_states}), got {start!r}")
        start = int(start)
        if graph.is_target(np.array([start]))[0]:
            return None
        moves = np.asarray(graph.moves, dtype=np.int64)
        parent = np.full(graph.num_states, -1, dtype=np.int64)
        via = np.full(graph.num_states, -1, dtype=np.int64)
        first = np.full(graph.num_states, -1, dtype=np.int64)  # the first move of the path to each state
        parent[start] = start
        layer = np.array([start])
        first_moves = allowed[moves]
        depth, reached = 0, 1
        while layer.size and (self.max_steps is None or depth < self.max_steps):
            successors = graph.successors(layer)
            if depth == 0:
                successors = np.where(first_moves[None, :], successors, -1)
            prev, column = np.nonzero(successors >= 0)
            nxt = successors[prev, column]
            fresh = parent[nxt] < 0
            prev, column, nxt = prev[fresh], column[fresh], nxt[fresh]
            begins = moves[column] if depth == 0 else first[layer[prev]]
            if first_move_cost is not None:  # each state's parent: on a path of cheapest first move
                order = np.argsort(first_move_cost[begins], kind="stable")
                prev, column, nxt, begins = prev[order], column[order], nxt[order], begins[order]
            nxt, pick = np.unique(nxt, return_index=True)  # else the first parent found, in the graph's move order
            parent[nxt] = layer[prev[pick]]
            via[nxt] = moves[column[pick]]
            first[nxt] = begins[pick]
            depth += 1
            reached += nxt.size
            targets = nxt[graph.is_target(nxt)]
            if targets.size and depth < self.min_steps:
                return None
            if targets.size:
                preference = graph.preference(targets)
                best = targets[preference == preference.max()]
                if first_move_cost is not None:
                    cost = first_move_cost[first[best]]
                    best = best[cost == cost.min()]
                goal = int(best[0] if best.size == 1 else best[int(rng.integers(best.size))])
                return _plan(graph.num_actions, goal, start, parent, via, reached)
            layer = nxt
        return None


def _plan(num_actions: int, goal: int, start: int, parent: np.ndarray, via: np.ndarray, reached: int) -> Plan:
    states, actions = [goal], []
    while states[-1] != start:
        actions.append(int(via[states[-1]]))
        states.append(int(parent[states[-1]]))
    states.reverse()
    actions.reverse()
    action = actions[0]
    one_hot = np.eye(num_actions)[action]
    best = np.full(num_actions, np.nan)
    return Plan(action, one_hot, one_hot, best, 0, reached,
                path=Path(np.array(actions, dtype=np.int64), np.array(states, dtype=np.int64)))
