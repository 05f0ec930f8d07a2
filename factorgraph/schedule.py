"""Schedules: the order in which messages are updated, as steps over a :class:`~factorgraph.layout.FlatLayout`.

A belief-propagation sweep (:class:`Sweep`) is a sequence of steps: each first refreshes the
variable-to-factor messages of some variables, then recomputes a set of factor-to-variable messages
from them. It is stored as flat arrays, so that the compiled loop of
:func:`~aifgraph.factorgraph.messages.run_sweeps` runs a whole sweep in one call.

- ``parallel`` (flooding): one step, every variable, every edge.
- ``serial``: a Gauss-Seidel sweep over factors in the order of a greedy colouring of the factors
  (two factors sharing a variable get different colours; factors are coloured in order of
  addition, each with the smallest colour free). Factors of one colour share no variable, so
  updating them together is exactly updating them one after another; the sweep visits the
  colours in order, each seeing the messages the previous colours produced.
- ``tree``: the two passes of exact belief propagation on a forest, rooted at the lowest-index
  variable of each component: leaves to roots, then roots to leaves, one step per factor depth.
  Each message is computed once, after every message it depends on.

A mean-field sweep (:class:`MeanFieldStep`) visits the classes of a greedy colouring of the
variables (two variables sharing a factor get different colours): all variables of one class are
updated together, which equals updating them one at a time.

Schedules are built on first use and cached in ``layout.derived``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .layout import FlatLayout

SCHEDULES = ("parallel", "serial")


@dataclass(frozen=True, eq=False)
class Sweep:
    """The steps of one belief-propagation sweep, as flat int64 arrays.

    Step ``t`` refreshes the variables ``refresh[refresh_ptr[t]:refresh_ptr[t + 1]]``, then recomputes
    the factor-to-variable messages of the edges ``edges[edge_ptr[t]:edge_ptr[t + 1]]`` (ascending).
    """

    refresh_ptr: np.ndarray
    refresh: np.ndarray
    edge_ptr: np.ndarray
    edges: np.ndarray

    @property
    def num_steps(self) -> int:
        return self.refresh_ptr.size - 1

    def step(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """The variables refreshed and the edges recomputed by step ``t``."""
        return (
            self.refresh[self.refresh_ptr[t] : self.refresh_ptr[t + 1]],
            self.edges[self.edge_ptr[t] : self.edge_ptr[t + 1]],
        )


def _flat_sweep(steps: list[tuple[np.ndarray, np.ndarray]]) -> Sweep:
    """A :class:`Sweep` from ``(variables, edges)`` pairs, one per step."""

    def pack(parts):
        ptr = np.concatenate([[0], np.cumsum([part.size for part in parts])]).astype(np.int64)
        values = np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, dtype=np.int64)
        return ptr, values

    refresh_ptr, refresh = pack([np.asarray(v, dtype=np.int64) for v, _ in steps])
    edge_ptr, edges = pack([np.sort(np.asarray(e, dtype=np.int64)) for _, e in steps])
    return Sweep(refresh_ptr, refresh, edge_ptr, edges)


@dataclass(frozen=True, eq=False)
class MeanFieldStep:
    """One step of a mean-field sweep.

    Attributes:
        edges: int64 edges of ``variables``, whose expected log factors are recomputed.
        variables: int64 variables whose ``q`` is then updated, all at once.
    """

    edges: np.ndarray
    variables: np.ndarray


@dataclass(frozen=True, eq=False)
class Forest:
    """A factor graph without cycles, rooted: what exact belief propagation and MAP backtracking need.

    Attributes:
        roots: the root variable of each connected component (its lowest-index variable).
        factor_order: every factor, in breadth-first order from the roots.
        parent_axis: ``(F,)`` the axis of each factor that leads to its root.
        depth: ``(F,)`` distance of each factor from its root, in factors (root factors have depth 1).
    """

    roots: np.ndarray
    factor_order: np.ndarray
    parent_axis: np.ndarray
    depth: np.ndarray


def _cached(layout: FlatLayout, name: str, build):
    if name not in layout.derived:
        layout.derived[name] = build(layout)
    return layout.derived[name]


def bp_sweep(layout: FlatLayout, schedule: str) -> Sweep:
    """One loopy belief-propagation sweep under ``schedule`` (one of :data:`SCHEDULES`)."""
    if schedule == "parallel":
        return _cached(layout, "parallel", lambda lay: _flat_sweep([(lay.all_variables, lay.all_edges)]))
    if schedule == "serial":
        return _cached(layout, "serial", _serial_sweep)
    raise ValueError(f"schedule must be one of {SCHEDULES}, got {schedule!r}")


def tree_sweep(layout: FlatLayout) -> Sweep:
    """The two passes of exact belief propagation; ValueError if the graph has a cycle."""
    return _cached(layout, "tree", _tree_sweep)


def forest(layout: FlatLayout) -> Forest | None:
    """The rooted forest of the graph, or None if the graph has a cycle."""
    return _cached(layout, "forest", _find_forest)


def meanfield_sweep(layout: FlatLayout) -> tuple[MeanFieldStep, ...]:
    """The steps of one mean-field sweep (one per variable colour)."""
    return _cached(layout, "meanfield", _meanfield_sweep)


def _factor_variables(layout: FlatLayout, factor: int) -> np.ndarray:
    return layout.edge_variable[layout.edges_of(factor)]


def _serial_sweep(layout: FlatLayout) -> Sweep:
    colours_at_variable: list[set[int]] = [set() for _ in range(layout.num_variables)]
    colour = np.zeros(layout.num_factors, dtype=np.int64)
    for f in range(layout.num_factors):
        variables = _factor_variables(layout, f)
        taken = set().union(*(colours_at_variable[v] for v in variables))
        c = next(c for c in range(len(taken) + 1) if c not in taken)
        colour[f] = c
        for v in variables:
            colours_at_variable[v].add(c)
    steps = []
    for c in range(int(colour.max(initial=-1)) + 1):
        members = np.isin(layout.edge_factor, np.nonzero(colour == c)[0])
        edges = np.nonzero(members)[0]
        steps.append((np.unique(layout.edge_variable[edges]), edges))
    return _flat_sweep(steps)


def _find_forest(layout: FlatLayout) -> Forest | None:
    seen_variable = np.zeros(layout.num_variables, dtype=bool)
    seen_factor = np.zeros(layout.num_factors, dtype=bool)
    parent_axis = np.zeros(layout.num_factors, dtype=np.int64)
    depth = np.zeros(layout.num_factors, dtype=np.int64)
    variable_depth = np.zeros(layout.num_variables, dtype=np.int64)
    roots, order = [], []
    for root in range(layout.num_variables):
        if seen_variable[root]:
            continue
        roots.append(root)
        seen_variable[root] = True
        queue = deque([root])
        while queue:
            v = queue.popleft()
            for e in layout.var_edges[layout.var_edge_ptr[v] : layout.var_edge_ptr[v + 1]]:
                f = layout.edge_factor[e]
                if seen_factor[f]:
                    continue
                seen_factor[f] = True
                parent_axis[f] = layout.edge_axis[e]
                depth[f] = variable_depth[v] + 1
                order.append(f)
                for u in _factor_variables(layout, f):
                    if not seen_variable[u]:
                        seen_variable[u] = True
                        variable_depth[u] = depth[f]
                        queue.append(u)
    nodes = layout.num_variables + layout.num_factors
    if layout.num_edges != nodes - len(roots):
        return None
    return Forest(np.array(roots, dtype=np.int64), np.array(order, dtype=np.int64), parent_axis, depth)


def _tree_sweep(layout: FlatLayout) -> Sweep:
    tree = forest(layout)
    if tree is None:
        raise ValueError("the graph has a cycle, so exact belief propagation does not apply; use method='bp'")
    factor_of_edge = layout.edge_factor
    towards_root = layout.edge_axis == tree.parent_axis[factor_of_edge]
    edge_depth = tree.depth[factor_of_edge]
    upward, downward = [], []
    for level in range(int(tree.depth.max(initial=0)), 0, -1):
        at_level = edge_depth == level
        parent_edges = np.nonzero(at_level & towards_root)[0]
        child_edges = np.nonzero(at_level & ~towards_root)[0]
        children = np.unique(layout.edge_variable[child_edges])
        parents = np.unique(layout.edge_variable[parent_edges])
        upward.append((children, parent_edges))
        downward.append((parents, child_edges))
    return _flat_sweep(upward + downward[::-1])


def _meanfield_sweep(layout: FlatLayout) -> tuple[MeanFieldStep, ...]:
    colours_at_factor: list[set[int]] = [set() for _ in range(layout.num_factors)]
    colour = np.zeros(layout.num_variables, dtype=np.int64)
    for v in range(layout.num_variables):
        factors = layout.edge_factor[layout.var_edges[layout.var_edge_ptr[v] : layout.var_edge_ptr[v + 1]]]
        taken = set().union(*(colours_at_factor[f] for f in factors))
        c = next(c for c in range(len(taken) + 1) if c not in taken)
        colour[v] = c
        for f in factors:
            colours_at_factor[f].add(c)
    steps = []
    for c in range(int(colour.max(initial=-1)) + 1):
        variables = np.nonzero(colour == c)[0].astype(np.int64)
        edges = np.nonzero(np.isin(layout.edge_variable, variables))[0]
        steps.append(MeanFieldStep(edges.astype(np.int64), variables))
    return tuple(steps)
