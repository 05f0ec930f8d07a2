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

**Table vectors**, float64: every compiled table, flattened in C order, one after another in storage
order (group by group, slot by slot inside a group), so group ``g``'s batch is one contiguous block,
seen without copying as ``(B, *shape)`` (:meth:`ShapeGroup.batch`). The compiled kernels
(:mod:`factorgraph.messages`) reach a factor's table through ``factor_table_offset`` and its axes
(in C order) through ``factor_edges``: one flat representation for every shape.

A layout describes structure, plus a view of each factor's table (the storage the factor owns);
the table vector is copied from those views at every inference (:meth:`FlatLayout.load_tables`), so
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
from numba import njit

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
        table_start: first table-vector entry of the batch (``B * table_size`` entries).
        table_size: entries of one table, ``prod(shape)``.
    """

    shape: tuple[int, ...]
    factors: np.ndarray
    variables: np.ndarray
    edge_start: np.ndarray
    entry_start: np.ndarray
    table_start: int
    table_size: int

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

    def batch(self, tables: np.ndarray) -> np.ndarray:
        """The group's tables in a flat table vector: a writable view, shape ``(B, *shape)``."""
        size = self.factors.size
        return tables[self.table_start : self.table_start + size * self.table_size].reshape(size, *self.shape)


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
        factor_table_offset: ``(F,)`` table-vector entry where each factor's table starts.
        factor_edge_ptr, factor_edges: the edges of factor ``f``, in axis order, are
            ``factor_edges[factor_edge_ptr[f]:factor_edge_ptr[f + 1]]``.
        table_segments: ``(F,)`` the table-vector start of each table, in storage order (ascending).
        table_views: per group, the views of its factors' tables, in slot order.
        derived: structures computed from the layout on first use, by name: schedules
            (:mod:`factorgraph.schedule`), elimination orders (:mod:`factorgraph.elimination`), the
            last zero propagation with the support it was run on (:mod:`factorgraph.support`).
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
    factor_table_offset: np.ndarray
    factor_edge_ptr: np.ndarray
    factor_edges: np.ndarray
    table_segments: np.ndarray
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
    def num_table_entries(self) -> int:
        """Length of a flat table vector."""
        last = self.groups[-1] if self.groups else None
        return 0 if last is None else last.table_start + last.size * last.table_size

    @property
    def max_states(self) -> int:
        return int(self.num_states.max(initial=1))

    @property
    def max_arity(self) -> int:
        return int(np.diff(self.factor_edge_ptr).max(initial=1))

    @property
    def degree(self) -> np.ndarray:
        """``(V,)`` number of edges at each variable."""
        return np.diff(self.var_edge_ptr)

    def edges_of(self, factor: int) -> np.ndarray:
        """The edges of a factor, one per axis, in axis order."""
        return self.factor_edges[self.factor_edge_ptr[factor] : self.factor_edge_ptr[factor + 1]]

    def load_tables(self) -> np.ndarray:
        """Copy the factors' current tables into a new flat table vector."""
        tables = np.empty(self.num_table_entries)
        flat, strided = self._flat_views
        if strided:
            flat = list(flat)
            for i in strided:
                flat[i] = flat[i].reshape(-1)
        if flat:
            np.concatenate(flat, out=tables)
        return tables

    @cached_property
    def _flat_views(self) -> tuple[list[np.ndarray], list[int]]:
        """Every table view in storage order, flattened once where that is a view of its storage (a
        C-contiguous table), and the positions of the others (grown tables with spare capacity,
        diagonals), which :meth:`load_tables` flattens, that is copies, at each call."""
        views = [view for group_views in self.table_views for view in group_views]
        contiguous = [view.flags.c_contiguous for view in views]
        flat = [view.reshape(-1) if plain else view for view, plain in zip(views, contiguous)]
        return flat, [i for i, plain in enumerate(contiguous) if not plain]

    def batches(self, tables: np.ndarray) -> tuple[np.ndarray, ...]:
        """The views ``(B, *shape)`` of a flat table vector, one per group."""
        return tuple(tables[start:stop].reshape(shape) for start, stop, shape in self._batch_slices)

    @cached_property
    def _batch_slices(self) -> tuple[tuple[int, int, tuple[int, ...]], ...]:
        """Per group: the table-vector range of its batch and the batch's shape ``(B, *shape)``."""
        return tuple(
            (group.table_start, group.table_start + group.size * group.table_size, (group.size, *group.shape))
            for group in self.groups
        )

    def uniform_messages(self) -> np.ndarray:
        """A flat message vector with every message uniform (``1 / d``)."""
        return 1.0 / self.num_states[self.edge_variable].repeat(self.num_states[self.edge_variable])

    @cached_property
    def all_edges(self) -> np.ndarray:
        """Every edge id, ascending."""
        return np.arange(self.num_edges, dtype=np.int64)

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


def _repeats(variables: tuple[Variable, ...]) -> bool:
    """Whether some variable appears twice in ``variables``."""
    k = len(variables)
    return k > 1 and (variables[0] is variables[1] if k == 2 else len(set(variables)) < k)


def compile_layout(variables: Sequence[Variable], factors: Sequence[Factor]) -> FlatLayout:
    """Compile ``variables`` (by ``index``) and ``factors`` (graph order) into a :class:`FlatLayout`."""
    num_states = np.array([v.num_states for v in variables], dtype=np.int64)
    var_offset = np.concatenate([[0], np.cumsum(num_states)]).astype(np.int64)
    scope_of = [factor.variables for factor in factors]
    table_of = [factor.table for factor in factors]
    for f, scope in enumerate(scope_of):
        if _repeats(scope):
            scope_of[f], table_of[f] = diagonal(scope, table_of[f])
    by_shape: dict[tuple[int, ...], list[int]] = {}
    for f, table in enumerate(table_of):
        by_shape.setdefault(table.shape, []).append(f)

    arity = np.fromiter(map(len, scope_of), dtype=np.int64, count=len(scope_of))
    factor_edge_ptr = np.concatenate([[0], np.cumsum(arity)]).astype(np.int64)
    factor_edges = np.zeros(factor_edge_ptr[-1], dtype=np.int64)
    factor_table_offset = np.zeros(len(factors), dtype=np.int64)
    groups, segments = [], []
    edge_variable, edge_factor, edge_group, edge_axis, edge_slot = [], [], [], [], []
    factor_group = np.zeros(len(factors), dtype=np.int64)
    factor_slot = np.zeros(len(factors), dtype=np.int64)
    num_edges, num_entries, num_tables = 0, 0, 0
    for g, (shape, members) in enumerate(by_shape.items()):
        members = np.array(members, dtype=np.int64)
        size, k = members.size, len(shape)
        slots = np.arange(size, dtype=np.int64)
        group_variables = np.fromiter(
            (v.index for f in members.tolist() for v in scope_of[f]), dtype=np.int64, count=size * k
        ).reshape(size, k)
        factor_group[members] = g
        factor_slot[members] = slots
        edge_start = num_edges + size * np.arange(k, dtype=np.int64)
        entry_start = num_entries + np.concatenate([[0], np.cumsum(size * np.array(shape[:-1]))]).astype(np.int64)
        table_size = int(np.prod(shape, dtype=np.int64))
        factor_table_offset[members] = num_tables + slots * table_size
        segments.append(num_tables + slots * table_size)
        factor_edges[factor_edge_ptr[members][:, None] + np.arange(k)] = edge_start[None, :] + slots[:, None]
        for axis in range(k):
            edge_variable.append(group_variables[:, axis])
            edge_factor.append(members)
            edge_group.append(np.full(size, g))
            edge_axis.append(np.full(size, axis))
            edge_slot.append(slots)
        groups.append(ShapeGroup(shape, members, group_variables, edge_start, entry_start, num_tables, table_size))
        num_edges += size * k
        num_entries += size * sum(shape)
        num_tables += size * table_size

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
        factor_table_offset=factor_table_offset,
        factor_edge_ptr=factor_edge_ptr,
        factor_edges=factor_edges,
        table_segments=flat(segments),
        table_views=tuple([table_of[f] for f in group.factors.tolist()] for group in groups),
    )


@dataclass(frozen=True, eq=False)
class Problem:
    """A graph frozen for one inference: its layout, current tables and evidence, and the handles.

    Attributes:
        layout: the compiled structure.
        table_data: flat table vector (module docstring), linear space, a copy of the factor tables.
        evidence: flat belief vector, linear space, not normalised: the evidence vector of each
            observed variable, ones for the others.
        variables: the graph's variables, by index.
        factors: the graph's factors, in order of addition.
    """

    layout: FlatLayout
    table_data: np.ndarray
    evidence: np.ndarray
    variables: tuple[Variable, ...]
    factors: tuple[Factor, ...]

    @cached_property
    def tables(self) -> tuple[np.ndarray, ...]:
        """One batch ``(B, *shape)`` per shape group: views of ``table_data``."""
        return self.layout.batches(self.table_data)

    def scaled(self) -> Problem:
        """This problem with each factor table and evidence vector divided by its largest entry
        (all-zero ones kept).

        Normalised messages and beliefs are the same for the scaled problem, and every sum of products
        of its entries is at most a count of entries, so no finite table overflows one. ``log Z`` is
        not scale-free: compute it from the original."""
        layout = self.layout
        tables = _divided_by_segment_max(self.table_data, layout.table_segments)
        return replace(self, table_data=tables, evidence=_divided_by_segment_max(self.evidence, layout.var_offset[:-1]))


@njit(cache=True)
def _divided_by_segment_max(values, starts):
    """``values`` with each segment (``starts[i]`` up to the next start, the last to the end) divided by
    its largest entry; an all-zero segment is kept as it is."""
    out = np.empty_like(values)
    for i in range(starts.size):
        low = starts[i]
        high = starts[i + 1] if i + 1 < starts.size else values.size
        top = 0.0
        for t in range(low, high):
            top = max(top, values[t])
        if not top > 0.0:
            top = 1.0
        for t in range(low, high):
            out[t] = values[t] / top
    return out
