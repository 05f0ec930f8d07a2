"""Elimination orders and the clique tree they induce: the structure exact inference runs on.

Variables are eliminated one at a time from the graph's **interaction graph** (two variables are
adjacent when some factor holds both). Eliminating ``v`` joins its remaining neighbours pairwise;
the pairs that were not yet adjacent are its **fill**. Eliminating ``v`` forms a clique of ``v`` and
its remaining neighbours, whose table has ``weight(v)`` = the product of their state counts entries.

Greedy orders eliminate, at each step, a variable of least score (the heuristics of exact solvers;
Kjaerulff 1990, Koller & Friedman sec. 9.4.3), each score a tuple compared in order:

- ``"min_fill"``: the number of fill edges, then the weight;
- ``"weighted_min_fill"``: the fill edges weighted by the product of their endpoints' state counts
  (a fill edge between two 10-state variables costs 100, between two binary ones 4), then the weight;
- ``"min_weight"``: the weight, then the number of fill edges;
- ``"min_degree"``: the number of remaining neighbours, then the weight.

Ties left after the score go to the lowest index in the deterministic run of each heuristic, and to a
seeded random rank in the restarts (:class:`EliminationConfig`), as exact solvers break them. Every
order's cliques are known without building a table, so each candidate is **predicted**: its largest
clique table and the sum of its clique tables, in entries. The order kept is the one of least
largest clique, then least total (a run is abandoned as soon as it cannot beat the best so far).

Step ``i`` eliminates ``order[i]`` and forms clique ``i``: ``order[i]`` followed by its remaining
neighbours, the clique's **separator**, in increasing index. Every separator variable is
eliminated later; the parent of clique ``i`` is the clique of the first of them to go, so parents
come after children and the cliques form a forest with the running-intersection property
(a junction tree, in the sense of Koller & Friedman, ch. 9-10). A factor lives in the clique of the
first of its variables to be eliminated, which holds all of them.

The largest clique table is checked against a limit (:func:`fitting_clique_tree`) before anything is
allocated, and the refusal names the predicted entries and bytes.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .layout import FlatLayout

HEURISTICS = ("min_fill", "weighted_min_fill", "min_weight", "min_degree")
"""The greedy scores, in the order they are tried (the first is kept on an exact tie of cost)."""

BYTES_PER_ENTRY = 8
"""Tables are float64."""


@dataclass(frozen=True)
class EliminationConfig:
    """How the elimination order is searched.

    Attributes:
        heuristics: the greedy scores tried, each once with ties to the lowest index (names from
            :data:`HEURISTICS`).
        restarts: further runs of each of ``randomised`` with the ties left after the score broken by a
            random rank; 0 for the deterministic runs only.
        randomised: the heuristics restarted with random tie-breaking (the fill scores: their ties are
            the common ones, and exact solvers restart them).
        seed: the seed of the random ranks, so the order is reproducible.
        restart_above: the restarts run only when the best deterministic order's clique tables total
            more entries than this: below it the exact run costs less than more search would.
    """

    heuristics: tuple[str, ...] = HEURISTICS
    restarts: int = 4
    randomised: tuple[str, ...] = ("min_fill", "weighted_min_fill")
    seed: int = 0
    restart_above: float = 2.0**20

    def __post_init__(self):
        for name, values in (("heuristics", self.heuristics), ("randomised", self.randomised)):
            object.__setattr__(self, name, tuple(values))
            unknown = [h for h in getattr(self, name) if h not in HEURISTICS]
            if unknown:
                raise ValueError(f"{name}: unknown heuristics {unknown}; expected names from {HEURISTICS}")
        if not self.heuristics:
            raise ValueError("heuristics: at least one heuristic is needed")
        if isinstance(self.restarts, bool) or not isinstance(self.restarts, (int, np.integer)) or self.restarts < 0:
            raise ValueError(f"restarts must be an integer >= 0, got {self.restarts!r}")


@dataclass(frozen=True, eq=False)
class CliqueTree:
    """A junction tree from one elimination order, and its predicted size.

    Attributes:
        order: ``(V,)`` the variables in elimination order.
        cliques: per step ``i``, the int64 variables of clique ``i``: ``order[i]`` first, then its
            separator in increasing index.
        parent: ``(V,)`` the parent clique of each clique, ``-1`` for a root (empty separator).
        home: ``(F,)`` the clique each factor lives in.
        position: ``(V,)`` the step at which each variable is eliminated (its own clique).
        clique_entries: ``(V,)`` float64, the entries of each clique table (product of its state counts).
        separator_entries: ``(V,)`` float64, the entries of each upward message (the clique table without
            its first variable).
        heuristic: the heuristic of the order, with ``" (random ties)"`` when a restart found it.
    """

    order: np.ndarray
    cliques: tuple[np.ndarray, ...]
    parent: np.ndarray
    home: np.ndarray
    position: np.ndarray
    clique_entries: np.ndarray
    separator_entries: np.ndarray
    heuristic: str

    @property
    def largest_clique(self) -> int:
        """The number of variables of the largest clique (the order's width plus one)."""
        return max((c.size for c in self.cliques), default=0)

    @property
    def largest_clique_entries(self) -> float:
        """The entries of the largest clique table."""
        return float(self.clique_entries.max(initial=0.0))

    @property
    def total_entries(self) -> float:
        """The entries of all clique tables together."""
        return float(self.clique_entries.sum())

    @property
    def predicted_bytes(self) -> float:
        """The bytes of the tables exact inference holds at its peak, known before any is allocated.

        Every clique's ``psi`` and belief (two tables per clique), every upward message, and two
        temporaries of the largest clique, float64; Python's and numpy's own overheads are not counted."""
        entries = 2.0 * self.total_entries + float(self.separator_entries.sum()) + 2.0 * self.largest_clique_entries
        return entries * BYTES_PER_ENTRY


def clique_tree(layout: FlatLayout, config: EliminationConfig = EliminationConfig()) -> CliqueTree:
    """The clique tree of ``layout``'s best predicted order under ``config``, cached on the layout.

    No table is allocated; its predicted size is on the tree (``largest_clique_entries``,
    ``total_entries``, ``predicted_bytes``)."""
    key = ("clique_tree", config)
    if key not in layout.derived:
        layout.derived[key] = _search(layout, config, None)
    return layout.derived[key]


def fitting_clique_tree(
    layout: FlatLayout, config: EliminationConfig, max_entries: int, names: Sequence[str]
) -> CliqueTree:
    """:func:`clique_tree`, or ValueError when every order tried needs a clique table of more than
    ``max_entries`` entries, raised before any table is allocated.

    The search stops each run at its first clique above the limit, so a refusal is quick; the
    message names that clique (the smallest such among the runs), its entries and bytes. A tree
    found under the limit is the one :func:`clique_tree` gives (runs above the limit lose anyway),
    and is cached as such."""
    found = _within(layout, config, max_entries)
    if not isinstance(found, CliqueTree):
        _refuse(float(found.entries[-1]), found.cliques[-1], found.heuristic, None, max_entries, names)
    if found.largest_clique_entries > max_entries:
        clique = found.cliques[int(np.argmax(found.clique_entries))].tolist()
        _refuse(found.largest_clique_entries, clique, found.heuristic, found.predicted_bytes, max_entries, names)
    return found


def clique_tree_within(layout: FlatLayout, config: EliminationConfig, max_entries: int) -> CliqueTree | None:
    """The tree :func:`fitting_clique_tree` gives, or None where it would refuse (same search, same cache)."""
    found = _within(layout, config, max_entries)
    if isinstance(found, CliqueTree) and found.largest_clique_entries <= max_entries:
        return found
    return None


def _within(layout: FlatLayout, config: EliminationConfig, max_entries: int) -> CliqueTree | _Order:
    """The cached tree, else the search under ``max_entries``: its tree (then cached), or the stopped run."""
    key = ("clique_tree", config)
    if key not in layout.derived:
        found = _search(layout, config, int(max_entries))
        if not isinstance(found, CliqueTree):
            return found
        layout.derived[key] = found
    return layout.derived[key]


def factor_scopes(layout: FlatLayout) -> list[np.ndarray]:
    """The variables of each factor (graph index), in axis order."""
    scopes: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * layout.num_factors
    for group in layout.groups:
        for slot, f in enumerate(group.factors):
            scopes[f] = group.variables[slot]
    return scopes


def interaction_graph(layout: FlatLayout) -> list[set[int]]:
    """Each variable's neighbours: the other variables of the factors that hold it."""
    adjacency: list[set[int]] = [set() for _ in range(layout.num_variables)]
    for scope in factor_scopes(layout):
        members = set(scope.tolist())
        for v in members:
            adjacency[v] |= members
    for v, neighbours in enumerate(adjacency):
        neighbours.discard(v)
    return adjacency


@dataclass
class _Order:
    """One greedy run: the order, each step's clique (eliminated variable first, then its separator
    in increasing index), each clique's entries (exact integers), and whether it ran to the end
    (else it stopped at the clique that made it lose, its last one)."""

    order: list[int]
    cliques: list[list[int]]
    entries: list[int]
    heuristic: str
    complete: bool

    @property
    def cost(self) -> tuple[int, int]:
        return max(self.entries, default=0), sum(self.entries)


def _search(layout: FlatLayout, config: EliminationConfig, max_entries: int | None) -> CliqueTree | _Order:
    """The tree of the best complete run, or (under a limit, when none fits) the stopped run whose
    last clique is the smallest."""
    adjacency = interaction_graph(layout)
    states = [int(s) for s in layout.num_states]
    rng = np.random.default_rng(config.seed)
    restarts = [[(h, rng.permutation(len(states))) for h in config.randomised] for _ in range(config.restarts)]
    best, stopped = None, None
    for i, (heuristic, rank) in enumerate([(h, None) for h in config.heuristics] + sum(restarts, [])):
        if i == len(config.heuristics) and best is not None and best.cost[1] <= config.restart_above:
            break
        bound = best.cost if best is not None else (None if max_entries is None else (max_entries, math.inf))
        run = greedy_order(adjacency, states, heuristic, rank, bound)
        if rank is not None:
            run.heuristic = f"{heuristic} (random ties)"
        if run.complete and (best is None or run.cost < best.cost):
            best = run
        elif not run.complete and best is None and (stopped is None or run.entries[-1] < stopped.entries[-1]):
            stopped = run
    if best is None:
        return stopped
    return _tree(best, states, factor_scopes(layout))


def greedy_order(
    adjacency: Sequence[set[int]],
    states: Sequence[int],
    heuristic: str,
    rank: np.ndarray | None = None,
    bound: tuple[int, float] | None = None,
) -> _Order:
    """One greedy elimination order.

    Args:
        adjacency: the interaction graph (not modified).
        states: each variable's state count.
        heuristic: the score, a name from :data:`HEURISTICS`.
        rank: ``(V,)`` the tie-break after the score (lowest first); ``None`` for the variable's index.
        bound: ``(largest, total)`` clique entries of an order to beat: the run stops (incomplete)
            as soon as its own cost can only be greater.

    The scores are kept up to date edge by edge: a fill edge ``b``-``c`` removes one missing pair
    from every common neighbour and adds to ``b`` the pairs of ``c`` with ``b``'s neighbours that
    are not ``c``'s (and the other way round); removing ``v`` then takes from each separator
    variable its pairs of ``v`` with its neighbours outside the separator. A step costs the sizes of
    the separator's neighbourhoods plus a neighbourhood per fill edge, not their squares.
    """
    if heuristic not in HEURISTICS:
        raise ValueError(f"heuristic must be one of {HEURISTICS}, got {heuristic!r}")
    num_variables = len(states)
    adjacency = [set(neighbours) for neighbours in adjacency]
    tie = list(range(num_variables)) if rank is None else [int(r) for r in rank]
    weighted_needed = heuristic == "weighted_min_fill"
    state_of = states.__getitem__
    fill, weighted_fill, weight = [0] * num_variables, [0] * num_variables, [0] * num_variables
    for v, neighbours in enumerate(adjacency):
        for u in neighbours:
            missing = neighbours - adjacency[u]
            missing.discard(u)
            fill[v] += len(missing)
            if weighted_needed:
                weighted_fill[v] += states[u] * sum(map(state_of, missing))
        fill[v] //= 2
        weighted_fill[v] //= 2
        weight[v] = states[v] * math.prod(map(state_of, neighbours))

    score = {
        "min_fill": lambda v: (fill[v], weight[v], tie[v]),
        "weighted_min_fill": lambda v: (weighted_fill[v], weight[v], tie[v]),
        "min_weight": lambda v: (weight[v], fill[v], tie[v]),
        "min_degree": lambda v: (len(adjacency[v]), weight[v], tie[v]),
    }[heuristic]

    def add_edge(b: int, c: int, changed: set[int]) -> None:
        near_b, near_c = adjacency[b], adjacency[c]
        small, large = (near_b, near_c) if len(near_b) <= len(near_c) else (near_c, near_b)
        pair_weight = states[b] * states[c]
        for w in small:
            if w in large:
                fill[w] -= 1
                weighted_fill[w] -= pair_weight
                changed.add(w)
        for end, other, only in ((b, c, near_b - near_c), (c, b, near_c - near_b)):
            fill[end] += len(only)
            if weighted_needed:
                weighted_fill[end] += states[other] * sum(map(state_of, only))
            weight[end] *= states[other]
        near_b.add(c)
        near_c.add(b)

    current = [score(v) for v in range(num_variables)]
    heap = [(current[v], v) for v in range(num_variables)]
    heapq.heapify(heap)
    eliminated = [False] * num_variables
    run = _Order([], [], [], heuristic, False)
    largest = total = 0
    while heap:
        key, v = heapq.heappop(heap)
        if eliminated[v] or key != current[v]:
            continue
        separator = adjacency[v]
        largest, total = max(largest, weight[v]), total + weight[v]
        run.order.append(v)
        run.cliques.append([v, *sorted(separator)])
        run.entries.append(weight[v])
        if bound is not None and (largest > bound[0] or (largest == bound[0] and total > bound[1])):
            return run
        eliminated[v] = True
        changed = set(separator)
        new_edges = [(b, c) for b in separator for c in separator - adjacency[b] if b < c]
        for b, c in new_edges:
            add_edge(b, c, changed)
        for a in separator:
            near = adjacency[a]
            near.discard(v)
            outside = near - separator
            fill[a] -= len(outside)
            if weighted_needed:
                weighted_fill[a] -= states[v] * sum(map(state_of, outside))
            weight[a] //= states[v]
        adjacency[v] = set()
        changed.discard(v)
        for u in changed:
            current[u] = score(u)
            heapq.heappush(heap, (current[u], u))
    run.complete = True
    return run


def _tree(run: _Order, states: Sequence[int], scopes: Sequence[np.ndarray]) -> CliqueTree:
    num_variables = len(states)
    order = np.array(run.order, dtype=np.int64)
    cliques = tuple(np.array(c, dtype=np.int64) for c in run.cliques)
    position = np.empty(num_variables, dtype=np.int64)
    position[order] = np.arange(num_variables)
    parent = np.array([int(position[c[1:]].min()) if c.size > 1 else -1 for c in cliques], dtype=np.int64)
    home = np.array([int(position[s].min()) for s in scopes], dtype=np.int64)
    clique_entries = np.array([float(e) for e in run.entries])
    first_states = np.array([float(states[v]) for v in order])
    return CliqueTree(order, cliques, parent, home, position, clique_entries, clique_entries / first_states,
                      run.heuristic)


def _refuse(entries: float, clique: list[int], heuristic: str, predicted_bytes: float | None,
            max_entries: int, names: Sequence[str]) -> None:
    shown = ", ".join(names[u] for u in clique[:12]) + (", ..." if len(clique) > 12 else "")
    whole = (f"; {predicted_bytes / 2**30:.3g} GiB of tables in all" if predicted_bytes is not None
             else " (each run stopped at its first clique above the limit: the whole order may need more)")
    raise ValueError(
        f"exact inference needs a clique table of {entries:.4g} entries ({entries * BYTES_PER_ENTRY / 2**30:.3g} GiB) "
        f"over {len(clique)} variables ({shown}) in the best elimination order found ({heuristic}), "
        f"width {'' if predicted_bytes is not None else 'at least '}{len(clique) - 1}, above max_clique_entries={max_entries}{whole}; use method='bp', or raise "
        f"max_clique_entries"
    )
