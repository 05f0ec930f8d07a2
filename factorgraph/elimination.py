"""Elimination orders and the clique tree they induce: the structure exact inference runs on.

Variables are eliminated one at a time from the graph's **interaction graph** (two variables are
adjacent when some factor holds both). Eliminating ``v`` joins its remaining neighbours pairwise;
the pairs that were not yet adjacent are its **fill**. The greedy **min-fill** order eliminates, at
each step, a variable of least fill, ties broken by least clique weight (``ln`` of the product of the
clique's state counts), then by lowest index, so the order is deterministic.

Step ``i`` eliminates ``order[i]`` and forms clique ``i``: ``order[i]`` followed by its remaining
neighbours, the clique's **separator**, in increasing index. Every separator variable is
eliminated later; the parent of clique ``i`` is the clique of the first of them to go, so parents
come after children and the cliques form a forest with the running-intersection property
(a junction tree, in the sense of Koller & Friedman, ch. 9-10). A factor lives in the clique of the
first of its variables to be eliminated, which holds all of them.

The largest clique table is checked against a limit while the order is built, so a graph whose
exact tables would not fit in memory is refused before anything is allocated.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .layout import FlatLayout


@dataclass(frozen=True, eq=False)
class CliqueTree:
    """A junction tree from one elimination order.

    Attributes:
        order: ``(V,)`` the variables in elimination order.
        cliques: per step ``i``, the int64 variables of clique ``i``: ``order[i]`` first, then its
            separator in increasing index.
        parent: ``(V,)`` the parent clique of each clique, ``-1`` for a root (empty separator).
        home: ``(F,)`` the clique each factor lives in.
        position: ``(V,)`` the step at which each variable is eliminated (its own clique).
    """

    order: np.ndarray
    cliques: tuple[np.ndarray, ...]
    parent: np.ndarray
    home: np.ndarray
    position: np.ndarray

    @property
    def largest_clique(self) -> int:
        """The number of variables of the largest clique (the order's width plus one)."""
        return max((c.size for c in self.cliques), default=0)


def clique_tree(layout: FlatLayout, max_entries: int, names: Sequence[str]) -> CliqueTree:
    """The min-fill clique tree of ``layout``, cached on it per ``max_entries``.

    Args:
        layout: the compiled graph.
        max_entries: the most entries a clique table may have.
        names: the variables' names, for the error message.

    Raises:
        ValueError: when the order needs a clique table of more than ``max_entries`` entries; the
            message names the clique's variables, its entries and the width reached.
    """
    key = ("clique_tree", int(max_entries))
    if key not in layout.derived:
        layout.derived[key] = _build(layout, max_entries, names)
    return layout.derived[key]


def factor_scopes(layout: FlatLayout) -> list[np.ndarray]:
    """The variables of each factor (graph index), in axis order."""
    scopes: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * layout.num_factors
    for group in layout.groups:
        for slot, f in enumerate(group.factors):
            scopes[f] = group.variables[slot]
    return scopes


def _build(layout: FlatLayout, max_entries: int, names: Sequence[str]) -> CliqueTree:
    num_variables = layout.num_variables
    log_states = np.log(layout.num_states.astype(np.float64))
    scopes = factor_scopes(layout)
    adjacency: list[set[int]] = [set() for _ in range(num_variables)]
    for scope in scopes:
        members = set(scope.tolist())
        for v in members:
            adjacency[v] |= members
    for v in range(num_variables):
        adjacency[v].discard(v)

    def cost(v: int) -> tuple[int, float]:
        neighbours = adjacency[v]
        fill = sum(len(neighbours - adjacency[u]) - 1 for u in neighbours) // 2
        return fill, float(log_states[v] + sum(log_states[u] for u in neighbours))

    current = [cost(v) for v in range(num_variables)]
    heap = [(*current[v], v) for v in range(num_variables)]
    heapq.heapify(heap)
    eliminated = np.zeros(num_variables, dtype=bool)
    order, cliques = [], []
    limit = np.log(float(max_entries))
    while heap:
        fill, weight, v = heapq.heappop(heap)
        if eliminated[v] or (fill, weight) != current[v]:
            continue
        separator = sorted(adjacency[v])
        if weight > limit + 1e-9:
            _refuse(layout, [v, *separator], names, max_entries)
        eliminated[v] = True
        order.append(v)
        cliques.append(np.array([v, *separator], dtype=np.int64))
        for u in separator:
            adjacency[u] |= adjacency[v]
            adjacency[u].discard(u)
            adjacency[u].discard(v)
        touched = set(separator).union(*(adjacency[u] for u in separator))
        for u in touched:
            current[u] = cost(u)
            heapq.heappush(heap, (*current[u], u))
        adjacency[v] = set()

    order = np.array(order, dtype=np.int64)
    position = np.empty(num_variables, dtype=np.int64)
    position[order] = np.arange(num_variables)
    parent = np.array(
        [int(position[c[1:]].min()) if c.size > 1 else -1 for c in cliques], dtype=np.int64
    )
    home = np.array([int(position[s].min()) for s in scopes], dtype=np.int64)
    return CliqueTree(order, tuple(cliques), parent, home, position)


def _refuse(layout: FlatLayout, clique: list[int], names: Sequence[str], max_entries: int) -> None:
    entries = float(np.prod(layout.num_states[clique].astype(np.float64)))
    shown = ", ".join(names[u] for u in clique[:12]) + (", ..." if len(clique) > 12 else "")
    raise ValueError(
        f"exact inference needs a clique table of {entries:.4g} entries ({entries * 8 / 2**30:.3g} GiB) over "
        f"{len(clique)} variables ({shown}): the min-fill elimination order reaches width {len(clique) - 1}, "
        f"above max_clique_entries={max_entries}; use method='bp', or raise max_clique_entries"
    )
