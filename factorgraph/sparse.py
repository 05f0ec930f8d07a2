"""A conditional factor whose columns are sparse: ``P(child | parents)`` with a few non-zero entries per column.

A dense ``B[next, prev, action]`` over ``n`` states costs ``n**2`` entries, although each state has only a few
successors. :class:`SparseConditionalFactor` stores each column (one assignment of the parents) as ``K`` slots,
``K`` a small capacity that doubles when a column needs more, so memory is linear in the number of columns.

Storage, with ``P = (d_1, ..., d_{k-1})`` the parents' shape (axis order ``(child, *parents)``, as
:class:`~factorgraph.factor.ConditionalFactor`):

- ``rows[*P, K]`` (int64): the child state of each slot, ``-1`` for an empty slot; slots fill left to right.
- ``counts[*P, K]``: Dirichlet counts of the slots (linear space, ``>= 0``).
- ``probs[*P, K]``: the table entries, the counts normalised over the slots of their column; a column with
  no counts is all zero (a parent assignment given no mass yet), as in the dense factor.

Learning has the dense factor's semantics: counts += lr * statistics, and only the touched columns are
renormalised. :meth:`SparseConditionalFactor.from_slots` rebuilds a factor from its ``rows`` and ``counts``
(e.g. read from a file), checking that learning could have left them. Growth costs the new entries: a new parent state adds empty columns; a new child state adds
nothing (it has probability 0 in every column until learnt), so only ``fill="zero"`` is accepted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .storage import GrowableArray
from .variable import Variable

EMPTY = -1
"""Value of ``rows`` in a slot that holds no entry."""


def _check_nonnegative(values: np.ndarray, name: str) -> None:
    if np.isnan(values).any() or not np.isfinite(values).all() or (values < 0).any():
        raise ValueError(f"{name} must be finite and non-negative")


class SparseConditionalFactor:
    """``P(child | parents)`` stored column by column in ``capacity`` slots; see the module docstring.

    Args:
        child: the variable on axis 0.
        parents: the variables on axes 1..k-1 (at least one).
        capacity: initial number of slots per column (>= 1); it doubles when a column needs more.
        name: for error messages and lookup.
    """

    def __init__(self, child: Variable, parents: Sequence[Variable], capacity: int = 2, name: str = "factor"):
        parents = tuple(parents)
        if not parents:
            raise ValueError(f"{name}: a conditional factor needs at least one parent")
        if isinstance(capacity, bool) or not isinstance(capacity, (int, np.integer)) or capacity < 1:
            raise ValueError(f"capacity must be an int >= 1, got {capacity!r}")
        self.variables = (child, *parents)
        self.name = name
        self._child_states = child.num_states
        shape = tuple(v.num_states for v in parents) + (int(capacity),)
        self._rows = GrowableArray(np.full(shape, EMPTY), dtype=np.int64)
        self._counts = GrowableArray(np.zeros(shape))
        self._probs = GrowableArray(np.zeros(shape))
        self._used = GrowableArray(np.zeros(shape[:-1]), dtype=np.int64)
        self._changed: list[np.ndarray] | None = None

    @classmethod
    def from_slots(cls, child: Variable, parents: Sequence[Variable], rows, counts,
                   name: str = "factor") -> "SparseConditionalFactor":
        """The factor whose slots are ``rows`` and ``counts`` (as :attr:`rows` and :attr:`counts` return them).

        Args:
            child, parents: the variables; their ``num_states`` give the shape.
            rows: ``(*P, K)`` integers, the child state of each slot or ``-1``; in each column the filled
                slots come first and hold distinct child states.
            counts: ``(*P, K)`` finite non-negative counts, 0 in the empty slots.
            name: for error messages and lookup.

        The probabilities are the counts normalised per column, as learning leaves them.
        """
        rows = np.asarray(rows)
        counts = np.asarray(counts)
        factor = cls(child, parents, capacity=max(1, rows.shape[-1]) if rows.ndim else 1, name=name)
        shape = factor._used.shape
        if rows.ndim != len(shape) + 1 or rows.shape[:-1] != shape or rows.shape[-1] < 1 or counts.shape != rows.shape:
            raise ValueError(f"{name}: rows and counts must both have shape {shape} + (K,) with K >= 1, "
                             f"got {rows.shape} and {counts.shape}")
        if rows.dtype.kind not in "iu":
            raise TypeError(f"{name}: rows must be integers, got {rows.dtype}")
        if counts.dtype.kind not in "fiu":
            raise TypeError(f"{name}: counts must be numbers, got {counts.dtype}")
        rows = rows.astype(np.int64)
        counts = counts.astype(np.float64)
        if rows.size and (rows.min() < EMPTY or rows.max() >= child.num_states):
            raise ValueError(f"{name}: rows must be in [-1, {child.num_states}), got {rows.min()}..{rows.max()}")
        filled = rows != EMPTY
        if (filled[..., 1:] & ~filled[..., :-1]).any():
            raise ValueError(f"{name}: in every column the filled slots must come first")
        ordered = np.sort(np.where(filled, rows, EMPTY), axis=-1)
        if ((ordered[..., 1:] == ordered[..., :-1]) & (ordered[..., 1:] != EMPTY)).any():
            raise ValueError(f"{name}: a column holds the same child state in two slots")
        _check_nonnegative(counts, f"counts of {name}")
        if (counts[~filled] != 0).any():
            raise ValueError(f"{name}: empty slots (rows -1) must have count 0")
        total = counts.sum(axis=-1, keepdims=True)
        factor._rows = GrowableArray(rows, dtype=np.int64)
        factor._counts = GrowableArray(counts)
        factor._probs = GrowableArray(counts / np.where(total > 0, total, 1.0))
        factor._used = GrowableArray(filled.sum(axis=-1), dtype=np.int64)
        return factor

    @property
    def child(self) -> Variable:
        return self.variables[0]

    @property
    def parents(self) -> tuple[Variable, ...]:
        return self.variables[1:]

    @property
    def shape(self) -> tuple[int, ...]:
        """The dense shape ``(d_child, *P)`` this factor stands for."""
        return (self._child_states,) + self._used.shape

    @property
    def capacity(self) -> int:
        """Slots per column, ``K``."""
        return self._rows.shape[-1]

    @property
    def rows(self) -> np.ndarray:
        """``(*P, K)`` child index of each slot, ``-1`` when empty (a view; do not write)."""
        return self._rows.array

    @property
    def counts(self) -> np.ndarray:
        """``(*P, K)`` Dirichlet counts of each slot (a view; do not write)."""
        return self._counts.array

    @property
    def probs(self) -> np.ndarray:
        """``(*P, K)`` probability of each slot; each column sums to 1 or is all zero (a view; do not write)."""
        return self._probs.array

    @property
    def nbytes(self) -> int:
        """Bytes allocated by the storage, spare capacity included."""
        return sum(int(np.prod(a.capacity)) * 8 for a in (self._rows, self._counts, self._probs, self._used))

    def axes_of(self, variable: Variable) -> list[int]:
        """The axes of this factor that index ``variable``."""
        return [i for i, v in enumerate(self.variables) if v is variable]

    def _check_indices(self, child, parents, values=0.0):
        """Indices (and values) broadcast to one flat shape, checked against the factor's shape."""
        if len(parents) != len(self.parents):
            raise ValueError(f"{self.name} has {len(self.parents)} parents, got {len(parents)} parent indices")
        arrays = []
        for axis, (index, n) in enumerate(zip((child, *parents), self.shape)):
            a = np.asarray(index)
            if a.size and not np.issubdtype(a.dtype, np.integer):
                raise TypeError(f"indices on axis {axis} of {self.name} must be integers, got {a.dtype}")
            a = a.astype(np.int64)
            if a.size and (a.min() < 0 or a.max() >= n):
                raise ValueError(f"indices on axis {axis} of {self.name} must be in [0, {n}), got {a.min()}..{a.max()}")
            arrays.append(a)
        try:
            *arrays, values = np.broadcast_arrays(*arrays, np.asarray(values, dtype=np.float64))
        except ValueError:
            raise ValueError(f"indices and values for {self.name} must broadcast to one shape") from None
        return arrays[0].ravel(), tuple(a.ravel() for a in arrays[1:]), values.ravel()

    def learn_entries(self, child, parents: Sequence, values, lr: float = 1.0) -> None:
        """Add ``lr * values`` to the counts of the entries ``(child[e], *parents[e])`` and renormalise their columns.

        Args:
            child: child index of each entry (int or int array).
            parents: one index (or index array) per parent.
            values: non-negative statistics of the entries; indices and values broadcast together.
            lr: learning rate, >= 0.
        """
        child, parents, values = self._check_indices(child, parents, values)
        _check_nonnegative(values, f"values for {self.name}")
        if not np.isfinite(lr) or lr < 0:
            raise ValueError(f"lr must be finite and >= 0, got {lr}")
        if not child.size:
            return
        columns = np.ravel_multi_index(parents, self._used.shape)
        # Merge duplicate entries so that each (column, child) takes one slot: one int key per pair, ordered
        # as the pairs (column first), when it fits in int64.
        children = max(self._child_states, 1)
        if self._used.array.size * children < 2 ** 62:
            keys, inverse = np.unique(columns * children + child, return_inverse=True)
            keys = np.stack([keys // children, keys % children])
        else:
            keys, inverse = np.unique(np.stack([columns, child]), axis=1, return_inverse=True)
        totals = np.bincount(inverse.ravel(), weights=lr * values, minlength=keys.shape[1])
        self._add(keys[0], keys[1], totals)

    def _add(self, columns: np.ndarray, child: np.ndarray, amounts: np.ndarray) -> None:
        """Add ``amounts`` at distinct ``(columns, child)`` pairs (flat column indices), ordered by column (as
        :meth:`learn_entries` merges them); renormalise the columns."""
        rows = self.rows.reshape(-1, self.capacity)
        match = rows[columns] == child[:, None]
        found = match.any(axis=1)
        slot = match.argmax(axis=1)  # 0 where not found
        new = ~found
        if not found.all():
            used = self._used.array.reshape(-1)
            new_columns = columns[new]  # ordered: each new entry's rank among its column's is its offset
            first = np.searchsorted(new_columns, new_columns, side="left")
            slot[new] = used[new_columns] + np.arange(new_columns.size) - first
            needed = int(slot.max()) + 1
            if needed > self.capacity:
                extra = max(needed, 2 * self.capacity) - self.capacity
                last = self._rows.ndim - 1
                self._rows.grow(last, extra, EMPTY)
                for storage in (self._counts, self._probs):
                    storage.grow(last, extra, 0.0)
                rows = self.rows.reshape(-1, self.capacity)
            rows[new_columns, slot[new]] = child[new]
            np.add.at(used, new_columns, 1)
        counts = self.counts.reshape(-1, self.capacity)
        counts[columns, slot] += amounts
        touched = columns[np.concatenate(([True], columns[1:] != columns[:-1]))]
        block = counts[touched]
        total = block.sum(axis=1, keepdims=True)
        self.probs.reshape(-1, self.capacity)[touched] = block / np.where(total > 0, total, 1.0)
        if self._changed is not None:
            self._changed.append(touched)

    def watch_columns(self) -> None:
        """Start recording the columns learning changes (:meth:`changed_columns`), so that a
        caller can keep something derived from a few columns up to date without reading them all."""
        if self._changed is None:
            self._changed = []

    def changed_columns(self) -> np.ndarray:
        """The flat indices (C order over the parents' shape ``P``) of the columns learnt (their probabilities
        renormalised) since the last call, or since :meth:`watch_columns`, sorted and distinct; the record
        is then cleared. Only learning changes probabilities (:meth:`rescale_counts` and
        :meth:`scale_column` keep them; a new parent state's columns are empty until learnt), so every
        column whose probabilities changed is among them."""
        if self._changed is None:
            raise ValueError(f"{self.name}: call watch_columns() before changed_columns()")
        changed = np.unique(np.concatenate(self._changed)) if self._changed else np.zeros(0, dtype=np.int64)
        self._changed = []
        return changed

    def learn_outer(self, child_belief, *parent_beliefs, lr: float = 1.0) -> None:
        """Learn from independent beliefs: ``counts += lr * q(child) (x) q(parent_1) (x) ...``.

        Each belief is a dense ``(d,)`` array, or its non-zero entries as a pair ``(indices, weights)`` (distinct
        indices; entries of weight 0 are dropped), so that a caller learning several times from one belief
        finds its support once. Only the entries where every belief is non-zero are touched, so the cost is
        the product of the supports; pass beliefs with small supports (e.g. pruned posteriors).
        """
        beliefs = (child_belief, *parent_beliefs)
        if len(beliefs) != len(self.variables):
            raise ValueError(f"{self.name} needs {len(self.variables)} beliefs, got {len(beliefs)}")
        supports, weights = [], []
        for b, n, v in zip(beliefs, self.shape, self.variables):
            if isinstance(b, tuple):
                s, w = self._checked_support(b, n, v)
            else:
                b = np.asarray(b, dtype=np.float64)
                if b.shape != (n,):
                    raise ValueError(f"belief over {v.name} has shape {b.shape}, expected ({n},)")
                s = np.flatnonzero(b)  # a NaN, infinite or negative entry is non-zero: checked below
                w = b[s]
                _check_nonnegative(w, f"belief over {v.name}")
            supports.append(s)
            weights.append(w)
        grids = np.meshgrid(*supports, indexing="ij")
        values = weights[0]
        for w in weights[1:]:
            values = np.multiply.outer(values, w)
        self.learn_entries(grids[0], [g for g in grids[1:]], values, lr)

    @staticmethod
    def _checked_support(pair: tuple, n: int, variable: Variable) -> tuple[np.ndarray, np.ndarray]:
        """``(indices, weights)`` of a belief given by its non-zero entries, checked, weight-0 entries dropped."""
        if len(pair) != 2:
            raise ValueError(f"belief over {variable.name} as a tuple must be (indices, weights), got {len(pair)} items")
        indices, w = np.asarray(pair[0]), np.asarray(pair[1], dtype=np.float64)
        if indices.ndim != 1 or w.shape != indices.shape or (indices.size and indices.dtype.kind not in "iu"):
            raise ValueError(f"belief over {variable.name}: indices and weights must be 1-D integers and numbers "
                             f"of one length, got {indices.shape} {indices.dtype} and {w.shape}")
        if indices.size and (indices.min() < 0 or indices.max() >= n):
            raise ValueError(f"belief over {variable.name}: indices must be in [0, {n})")
        _check_nonnegative(w, f"belief over {variable.name}")
        keep = w != 0
        return indices[keep].astype(np.int64), w[keep]

    def rescale_counts(self, total: float = 1.0) -> None:
        """Set every column's counts to its probabilities times ``total`` (pymdp's ``dirichlet_like``): the
        posterior mean is kept, the accumulated evidence is forgotten. Empty columns stay empty."""
        if not (np.isfinite(total) and total > 0):
            raise ValueError(f"total must be finite and > 0, got {total}")
        self.counts[...] = total * self.probs

    def scale_column(self, parents: Sequence[int], factor: float) -> None:
        """Multiply one column's counts by ``factor`` in (0, 1]: its probabilities are kept, and the evidence
        it holds weighs ``factor`` times as much against what is learnt next (forgetting)."""
        if not (isinstance(factor, (int, float)) and 0 < factor <= 1):
            raise ValueError(f"factor must be in (0, 1], got {factor!r}")
        _, index, _ = self._check_indices(0, parents)
        index = tuple(int(i[0]) for i in index)
        self.counts[index] *= factor

    def column(self, *parents: int) -> tuple[np.ndarray, np.ndarray]:
        """``(child_states, probabilities)`` of the non-empty slots of one column."""
        _, index, _ = self._check_indices(0, parents)
        index = tuple(int(i[0]) for i in index)
        rows = self.rows[index]
        keep = rows != EMPTY
        return rows[keep], self.probs[index][keep]

    def likelihood(self, child: int, counts: bool = False) -> np.ndarray:
        """``P(child | parents)`` for one child state, over every parent assignment: shape ``P`` (with
        ``counts``, the Dirichlet counts of those entries instead)."""
        self._check_indices(child, [0] * len(self.parents))
        return np.where(self.rows == child, self.counts if counts else self.probs, 0.0).sum(axis=-1)

    def predict(self, *parent_beliefs) -> np.ndarray:
        """The child distribution ``sum_parents P(child | parents) prod_i q_i(parent_i)``, shape ``(d_child,)``.

        Args:
            parent_beliefs: per parent, a belief ``(d_i,)`` (linear, non-negative) or an int (that parent
                known). The cost is the product of the beliefs' supports times ``K``.
        """
        if len(parent_beliefs) != len(self.parents):
            raise ValueError(f"{self.name} needs {len(self.parents)} parent beliefs, got {len(parent_beliefs)}")
        index, weights = [], []
        for b, n, v in zip(parent_beliefs, self.shape[1:], self.parents):
            if isinstance(b, (int, np.integer)) and not isinstance(b, bool):
                if not 0 <= b < n:
                    raise ValueError(f"index of {v.name} must be in [0, {n}), got {b}")
                index.append(np.array([b]))
                weights.append(np.ones(1))
                continue
            b = np.asarray(b, dtype=np.float64)
            if b.shape != (n,):
                raise ValueError(f"belief over {v.name} has shape {b.shape}, expected ({n},) or an int")
            s = np.flatnonzero(b)
            index.append(s)
            weights.append(b[s])
        grid = np.ix_(*index)
        w = weights[0]
        for extra in weights[1:]:
            w = np.multiply.outer(w, extra)
        rows = self.rows[grid]
        mass = self.probs[grid] * w[..., None]
        keep = rows != EMPTY
        return np.bincount(rows[keep], mass[keep], minlength=self._child_states)

    def dense_block(self, child_states: np.ndarray, *parent_states: np.ndarray, counts: bool = False) -> np.ndarray:
        """The dense sub-table on the given states: ``out[i, j_1, ...] = P(child_states[i] | parent_states...)``
        (with ``counts``, the Dirichlet counts of those entries instead).

        Entries whose child is not in ``child_states`` are dropped (so a column sums to less than 1 when
        ``child_states`` does not cover its support).
        """
        child_states = np.asarray(child_states, dtype=np.int64)
        local = np.full(self._child_states, EMPTY, dtype=np.int64)
        local[child_states] = np.arange(child_states.size)
        grid = np.ix_(*[np.asarray(p, dtype=np.int64) for p in parent_states])
        rows = self.rows[grid]
        probs = (self.counts if counts else self.probs)[grid]
        target = np.where(rows != EMPTY, local[np.maximum(rows, 0)], EMPTY)
        keep = target != EMPTY
        out = np.zeros((child_states.size,) + rows.shape[:-1])
        position = np.nonzero(keep)
        np.add.at(out, (target[keep],) + position[:-1], probs[keep])
        return out

    def dense(self) -> np.ndarray:
        """The full dense table ``(d_child, *P)`` (for tests, scoring and small models)."""
        return self.dense_block(np.arange(self._child_states), *[np.arange(n) for n in self.shape[1:]])

    def grow(self, axis: int, k: int, fill="zero") -> None:
        """Append ``k`` states on ``axis``; only ``fill="zero"`` (no mass on the new entries) is supported.

        The graph updates the variable's ``num_states``. A parent axis gains empty columns; the child axis
        only its size.
        """
        if not (isinstance(fill, str) and fill == "zero"):
            raise ValueError(f"{self.name} is sparse: growth fill must be 'zero' (got {fill!r}); learn entries instead")
        if not 0 <= axis < len(self.variables):
            raise ValueError(f"axis must be in [0, {len(self.variables)}), got {axis}")
        if axis == 0:
            self._child_states += k
            return
        # learning writes through a (columns, slots) reshape of the tables, which stays a view only while no
        # parent axis but the first has spare capacity: the others grow to their exact size (a copy, rare)
        exact = axis > 1
        self._rows.grow(axis - 1, k, EMPTY, exact=exact)
        self._counts.grow(axis - 1, k, 0.0, exact=exact)
        self._probs.grow(axis - 1, k, 0.0, exact=exact)
        self._used.grow(axis - 1, k, 0, exact=exact)

    def __repr__(self) -> str:
        names = ", ".join(v.name for v in self.variables)
        return f"SparseConditionalFactor({self.name!r}, ({names}), shape={self.shape}, capacity={self.capacity})"
