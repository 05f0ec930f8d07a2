"""The flat layout: a factor graph compiled into flat arrays and index maps (PGMax's layout).

Every (factor, axis) pair is an **edge**. Factors with the same table shape form a
:class:`ShapeGroup` whose tables are stacked into one batch ``(B, d_0, ..., d_{k-1})``. Edges are
numbered group by group, then axis by axis, then factor by factor inside the group, so the messages
of one (group, axis) pair are one contiguous block of a flat message vector, seen without copying
as an array ``(B, d_axis)`` (:meth:`ShapeGroup.block`).

Two kinds of flat vector, float64, linear space:

- **message vectors**, length ``num_entries``: entry ``edge_offset[e] + s`` is state ``s`` of the
  message on edge ``e``. The same layout holds factor-to-variable and variable-to-factor messages.
- **belief vectors** (beliefs, evidence), length ``num_belief_entries``: entry ``var_offset[v] + s``
  is state ``s`` of variable ``v``.

A factor that holds one variable on several axes (``f(x, x, y)``) is compiled as its **diagonal**
over its distinct variables, in order of first appearance (``g(x, y) = f(x, x, y)``): the joint can
only visit entries where the repeated axes agree, so every algorithm treats such a factor exactly,
as a factor over fewer variables. Shapes, groups and edges below are those of the compiled factors.

A layout describes structure, plus a view of each factor's table (the storage the factor owns);
the batches are copied from those views at every inference (:meth:`FlatLayout.load_tables`), so
learning or any other in-place change of a table between two calls is always seen. A growth
changes a factor's shape and may move its storage, so a layout is valid until the structure changes
(the graph then compiles a new one). Schedules derived from the structure are built on first use and cached on
the layout.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .factor import Factor
from .variable import Variable


@dataclass(frozen=True, eq=False)
class ShapeGroup:
    """The factors that share one table shape.

    Attributes:
        shape: the table shape ``(d_0, ..., d_{k-1})``.
        factors: ``(B,)`` graph indices of the factors, in order of addition; batch slot ``b`` holds
            factor ``factors[b]``.
        variables: ``(B, k)`` the variable index on each axis of each factor.
        edge_start: ``(k,)`` the edge of (slot ``b``, axis ``i``) is ``edge_start[i] + b``.
        entry_start: ``(k,)`` first message-vector entry of axis ``i``'s block (``B * d_i`` entries).
    """

    shape: tuple[int, ...]
    factors: np.ndarray
    variables: np.ndarray
    edge_start: np.ndarray
    entry_start: np.ndarray

    @property
    def size(self) -> int:
        """The batch size ``B``."""
        return self.factors.size

    @property
    def arity(self) -> int:
        """The number of axes ``k``."""
        return len(self.shape)

    def block(self, vector: np.ndarray, axis: int) -> np.ndarray:
        """The messages of ``axis`` in a flat message ``vector``: a writable view, shape ``(B, d_axis)``."""
        start = self.entry_start[axis]
        return vector[start : start + self.size * self.shape[axis]].reshape(self.size, self.shape[axis])


@dataclass(frozen=True, eq=False)
class EdgeSet:
    """A set of edges whose messages are computed together, split by (group, axis).

    Attributes:
        blocks: ``((group, axis, slots), ...)``; ``slots`` is an int array of batch slots of that group,
            or ``None`` for all of them (then no table or message is copied).
        entries: int64 message-vector entries of all these edges.
    """

    blocks: tuple[tuple[int, int, np.ndarray | None], ...]
    entries: np.ndarray


@dataclass(frozen=True, eq=False)
class FlatLayout:
    """A compiled factor graph; see the module docstring for the numbering conventions.

    Attributes:
        num_states: ``(V,)`` states of each variable.
        var_offset: ``(V + 1,)`` belief-vector offset of each variable.
        groups: the shape groups, in order of first appearance of their shape.
        edge_variable, edge_factor, edge_group, edge_axis, edge_slot: ``(E,)`` per edge: its variable,
            its factor (graph index), its group, the factor axis it stands for, its batch slot.
        edge_offset: ``(E + 1,)`` message-vector offset of each edge.
        entry_belief: ``(num_entries,)`` the belief-vector entry each message entry refers to.
        var_edge_ptr, var_edges: the edges of variable ``v`` are
            ``var_edges[var_edge_ptr[v]:var_edge_ptr[v + 1]]`` (compressed sparse rows).
        factor_group, factor_slot: ``(F,)`` where each factor sits in the batches.
        table_views: per group, the views of its factors' tables, in slot order.
        derived: structures computed from the layout on first use (schedules), by name; filled by
            :mod:`factorgraph.schedule`.
    """

    num_states: np.ndarray
    var_offset: np.ndarray
    groups: tuple[ShapeGroup, ...]
    edge_variable: np.ndarray
    edge_factor: np.ndarray
    edge_group: np.ndarray
    edge_axis: np.ndarray
    edge_slot: np.ndarray
    edge_offset: np.ndarray
    entry_belief: np.ndarray
    var_edge_ptr: np.ndarray
    var_edges: np.ndarray
    factor_group: np.ndarray
    factor_slot: np.ndarray
    table_views: tuple[list[np.ndarray], ...]
    derived: dict = field(default_factory=dict, repr=False)

    @property
    def num_variables(self) -> int:
        return self.num_states.size

    @property
    def num_factors(self) -> int:
        return self.factor_group.size

    @property
    def num_edges(self) -> int:
        return self.edge_variable.size

    @property
    def num_entries(self) -> int:
        """Length of a flat message vector."""
        return int(self.edge_offset[-1])

    @property
    def num_belief_entries(self) -> int:
        """Length of a flat belief vector."""
        return int(self.var_offset[-1])

    @property
    def max_states(self) -> int:
        return int(self.num_states.max(initial=1))

    @property
    def degree(self) -> np.ndarray:
        """``(V,)`` number of edges at each variable."""
        return np.diff(self.var_edge_ptr)

    def factor_edges(self, factor: int) -> np.ndarray:
        """The edges of a factor, one per axis, in axis order."""
        group = self.groups[self.factor_group[factor]]
        return group.edge_start + self.factor_slot[factor]

    def load_tables(self) -> tuple[np.ndarray, ...]:
        """Copy the factors' current tables into one batch ``(B, *shape)`` per group."""
        return tuple(np.array(views, dtype=np.float64) for views in self.table_views)

    def uniform_messages(self) -> np.ndarray:
        """A flat message vector with every message uniform (``1 / d``)."""
        return 1.0 / self.num_states[self.edge_variable].repeat(self.num_states[self.edge_variable])

    def edge_set(self, edges: np.ndarray) -> EdgeSet:
        """The :class:`EdgeSet` of the given edge ids (any order; duplicates not allowed)."""
        edges = np.sort(np.asarray(edges, dtype=np.int64))
        groups, axes = self.edge_group[edges], self.edge_axis[edges]
        blocks = []
        for g, axis in np.unique(np.stack([groups, axes], axis=1), axis=0).tolist():
            blocks.append((g, axis, self.edge_slot[edges[(groups == g) & (axes == axis)]]))
        sizes = self.edge_offset[edges + 1] - self.edge_offset[edges]
        starts = np.repeat(self.edge_offset[edges], sizes)
        within = np.arange(sizes.sum()) - np.repeat(np.cumsum(sizes) - sizes, sizes)
        return EdgeSet(tuple(blocks), starts + within)

    @cached_property
    def all_edges(self) -> EdgeSet:
        """Every edge, one block per (group, axis), no copies."""
        blocks = tuple((g, axis, None) for g, group in enumerate(self.groups) for axis in range(group.arity))
        return EdgeSet(blocks, np.arange(self.num_entries, dtype=np.int64))

    @cached_property
    def all_variables(self) -> np.ndarray:
        return np.arange(self.num_variables, dtype=np.int64)


_LETTERS = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"


def diagonal(variables: Sequence[Variable], array: np.ndarray) -> tuple[tuple[Variable, ...], np.ndarray]:
    """The distinct ``variables`` (order of first appearance) and ``array``'s diagonal over them.

    ``array`` has one axis per entry of ``variables``; the diagonal is a writable view of it (``array``
    itself when no variable repeats)."""
    distinct = tuple(dict.fromkeys(variables))
    if len(distinct) == len(variables):
        return distinct, array
    letter = {v: _LETTERS[i] for i, v in enumerate(distinct)}
    subscripts = "".join(letter[v] for v in variables) + "->" + "".join(letter[v] for v in distinct)
    return distinct, np.einsum(subscripts, array)


def compile_layout(variables: Sequence[Variable], factors: Sequence[Factor]) -> FlatLayout:
    """Compile ``variables`` (by ``index``) and ``factors`` (graph order) into a :class:`FlatLayout`."""
    num_states = np.array([v.num_states for v in variables], dtype=np.int64)
    var_offset = np.concatenate([[0], np.cumsum(num_states)]).astype(np.int64)
    scopes = [diagonal(factor.variables, factor.table) for factor in factors]
    by_shape: dict[tuple[int, ...], list[int]] = {}
    for f, (_, table) in enumerate(scopes):
        by_shape.setdefault(table.shape, []).append(f)

    groups = []
    edge_variable, edge_factor, edge_group, edge_axis, edge_slot = [], [], [], [], []
    factor_group = np.zeros(len(factors), dtype=np.int64)
    factor_slot = np.zeros(len(factors), dtype=np.int64)
    num_edges, num_entries = 0, 0
    for g, (shape, members) in enumerate(by_shape.items()):
        members = np.array(members, dtype=np.int64)
        size, arity = members.size, len(shape)
        group_variables = np.array([[v.index for v in scopes[f][0]] for f in members], dtype=np.int64)
        group_variables = group_variables.reshape(size, arity)
        factor_group[members] = g
        factor_slot[members] = np.arange(size)
        edge_start = num_edges + size * np.arange(arity, dtype=np.int64)
        entry_start = num_entries + np.concatenate([[0], np.cumsum(size * np.array(shape[:-1]))]).astype(np.int64)
        for axis in range(arity):
            edge_variable.append(group_variables[:, axis])
            edge_factor.append(members)
            edge_group.append(np.full(size, g))
            edge_axis.append(np.full(size, axis))
            edge_slot.append(np.arange(size))
        num_edges += size * arity
        num_entries += size * sum(shape)
        groups.append(ShapeGroup(shape, members, group_variables, edge_start, entry_start))

    def flat(parts):
        return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, dtype=np.int64)

    edge_variable = flat(edge_variable)
    edge_size = num_states[edge_variable]
    edge_offset = np.concatenate([[0], np.cumsum(edge_size)]).astype(np.int64)
    within = np.arange(edge_offset[-1]) - np.repeat(edge_offset[:-1], edge_size)
    entry_belief = np.repeat(var_offset[:-1][edge_variable], edge_size) + within
    var_edges = np.argsort(edge_variable, kind="stable").astype(np.int64)
    var_edge_ptr = np.concatenate([[0], np.cumsum(np.bincount(edge_variable, minlength=len(variables)))])
    return FlatLayout(
        num_states=num_states,
        var_offset=var_offset,
        groups=tuple(groups),
        edge_variable=edge_variable,
        edge_factor=flat(edge_factor),
        edge_group=flat(edge_group),
        edge_axis=flat(edge_axis),
        edge_slot=flat(edge_slot),
        edge_offset=edge_offset,
        entry_belief=entry_belief.astype(np.int64),
        var_edge_ptr=var_edge_ptr.astype(np.int64),
        var_edges=var_edges,
        factor_group=factor_group,
        factor_slot=factor_slot,
        table_views=tuple([scopes[f][1] for f in group.factors] for group in groups),
    )


@dataclass(frozen=True, eq=False)
class Problem:
    """A graph frozen for one inference: its layout, current tables and evidence, and the handles.

    Attributes:
        layout: the compiled structure.
        tables: one batch ``(B, *shape)`` per shape group, linear space, copies of the factor tables.
        evidence: flat belief vector, linear space, not normalised: the evidence vector of each
            observed variable, ones for the others.
        variables: the graph's variables, by index.
        factors: the graph's factors, in order of addition.
    """

    layout: FlatLayout
    tables: tuple[np.ndarray, ...]
    evidence: np.ndarray
    variables: tuple[Variable, ...]
    factors: tuple[Factor, ...]

    def scaled(self) -> Problem:
        """This problem with each factor table and evidence vector divided by its largest entry
        (all-zero ones kept).

        Normalised messages and beliefs are the same for the scaled problem, and every sum of products
        of its entries is at most a count of entries, so no finite table overflows one. ``log Z`` is
        not scale-free: compute it from the original."""
        tables = tuple(table / _largest(table.reshape(table.shape[0], -1), table.ndim) for table in self.tables)
        top = np.maximum.reduceat(self.evidence, self.layout.var_offset[:-1])
        top = np.where(top > 0, top, 1.0)
        return replace(self, tables=tables, evidence=self.evidence / np.repeat(top, self.layout.num_states))


def _largest(rows: np.ndarray, ndim: int) -> np.ndarray:
    """Each row's largest entry (1 for an all-zero row), shaped to broadcast over a ``ndim`` batch."""
    top = rows.max(axis=1, initial=0.0)
    return np.where(top > 0, top, 1.0).reshape((-1,) + (1,) * (ndim - 1))
