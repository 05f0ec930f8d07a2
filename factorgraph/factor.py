"""Factors: non-negative tables over an ordered tuple of variables, and conditional factors that learn.

Tables are stored in **linear space** (non-negative float64, zeros allowed) in a
:class:`~factorgraph.storage.GrowableArray`, axis ``i`` indexing the states of ``variables[i]``.
Algorithms keep numerical scale under control by normalising messages and recording the log of each
normaliser, so no table is ever rescaled in place.

A :class:`ConditionalFactor` is ``P(child | parents)`` with axis order ``(child, *parents)``, the
pymdp convention (``A[obs, state]``, ``B[next, prev, action]``): every column ``table[:, j...]`` sums
to 1, or is all zero (a parent state that has been given no mass yet, e.g. after a ``"zero"``
growth). It may carry Dirichlet ``counts`` of the same shape; learning adds expected statistics to
the counts and the table becomes the normalised counts.

Growth fills (``fill`` argument of :meth:`Factor.grow`):

- ``"zero"``: the new entries are 0, so new states carry no mass and every existing belief is unchanged.
- ``"uniform"``: a plain factor gets 1 in the new entries (a neutral potential); a conditional factor
  growing a parent gets new columns uniform over the child (counts of 1 when it has counts); growing
  the child, the new child states get the weight (or count) of an average existing state and every
  column is renormalised.
- an array broadcastable to the new slab: those values (a conditional factor renormalises the columns
  it touched).
- :class:`AxisFills`: one of the above per axis, for a factor that holds the variable on several axes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .storage import GrowableArray
from .variable import Variable

FILLS = ("zero", "uniform")


class AxisFills(tuple):
    """One growth fill per axis of a factor on which the grown variable appears, in axis order.

    For a factor that holds a variable on several axes, such as ``B[s_next, s_prev, a]`` growing ``s``:
    ``AxisFills("zero", "uniform")`` gives the new states no mass as successors and uniform successors of
    their own. Axes grow in order, so a later axis's fill also covers the entries the earlier axes added.
    """

    def __new__(cls, *fills):
        if not fills:
            raise ValueError("AxisFills needs one fill per axis, got none")
        return super().__new__(cls, fills)


def _check_table(table, variables: Sequence[Variable], name: str) -> np.ndarray:
    if not isinstance(table, np.ndarray) and not isinstance(table, (list, tuple)):
        raise TypeError(f"{name} must be a numpy array, got {type(table).__name__}")
    table = np.asarray(table)
    if not (np.issubdtype(table.dtype, np.floating) or np.issubdtype(table.dtype, np.integer)):
        raise TypeError(f"{name} must hold real numbers, got dtype {table.dtype}")
    table = table.astype(np.float64)
    expected = tuple(v.num_states for v in variables)
    if table.shape != expected:
        names = ", ".join(v.name for v in variables)
        raise ValueError(f"{name} has shape {table.shape}, expected {expected} for variables ({names})")
    if np.isnan(table).any():
        raise ValueError(f"{name} contains NaN")
    if not np.isfinite(table).all():
        raise ValueError(f"{name} contains infinite entries")
    if (table < 0).any():
        raise ValueError(f"{name} contains negative entries (tables are non-negative, linear space)")
    return table


def checked_batch(tables, count: int, shape: tuple[int, ...]) -> np.ndarray:
    """``tables`` as a float64 ``(count, *shape)`` batch (a single ``shape`` table is repeated), checked
    in one pass like :func:`_check_table`; a view, so the caller copies each table it keeps."""
    if not isinstance(tables, (np.ndarray, list, tuple)):
        raise TypeError(f"tables must be a numpy array, got {type(tables).__name__}")
    tables = np.asarray(tables)
    if not (np.issubdtype(tables.dtype, np.floating) or np.issubdtype(tables.dtype, np.integer)):
        raise TypeError(f"tables must hold real numbers, got dtype {tables.dtype}")
    tables = tables.astype(np.float64, copy=False)
    if tables.shape == shape:
        tables = np.broadcast_to(tables, (count, *shape))
    if tables.shape != (count, *shape):
        raise ValueError(f"tables has shape {tables.shape}, expected {(count, *shape)} or {shape}")
    if np.isnan(tables).any():
        raise ValueError("tables contains NaN")
    if not np.isfinite(tables).all():
        raise ValueError("tables contains infinite entries")
    if (tables < 0).any():
        raise ValueError("tables contains negative entries (tables are non-negative, linear space)")
    return tables


def normalise_columns(values: np.ndarray) -> np.ndarray:
    """Normalise over axis 0; a column summing to zero stays zero (a parent state given no mass yet)."""
    total = values.sum(axis=0, keepdims=True)
    return values / np.where(total > 0, total, 1.0)


class Factor:
    """A non-negative table over ``variables`` (linear space).

    Args:
        variables: the ordered variables; axis ``i`` of ``table`` indexes ``variables[i]``.
        table: shape ``tuple(v.num_states for v in variables)``, non-negative and finite.
        name: for error messages and lookup.
    """

    def __init__(self, variables: Sequence[Variable], table, name: str = "factor"):
        self.variables = tuple(variables)
        self.name = name
        self._table = GrowableArray(_check_table(table, self.variables, f"table of {name}"))

    @classmethod
    def from_checked(cls, variables: Sequence[Variable], table: np.ndarray, name: str) -> Factor:
        """A factor over a float64 table already checked (:func:`checked_batch`), not copied: the caller
        hands ``table`` over (it may be a row of a batch no one else holds)."""
        factor = object.__new__(cls)
        factor.variables = tuple(variables)
        factor.name = name
        factor._table = GrowableArray.adopt(table)
        return factor

    @property
    def table(self) -> np.ndarray:
        """View of the table, shape ``(d_0, ..., d_{k-1})``."""
        return self._table.array

    @property
    def shape(self) -> tuple[int, ...]:
        return self._table.shape

    def axes_of(self, variable: Variable) -> list[int]:
        """The axes of this factor that index ``variable``."""
        return [i for i, v in enumerate(self.variables) if v is variable]

    def grow(self, axis: int, k: int, fill="zero") -> None:
        """Append ``k`` states on ``axis`` (the variable's ``num_states`` is updated by the graph)."""
        self._table.grow(axis, k, self._fill_value(fill, axis, k))

    def _fill_value(self, fill, axis: int, k: int):
        if isinstance(fill, str):
            if fill == "zero":
                return 0.0
            if fill == "uniform":
                return 1.0
            raise ValueError(f"fill must be one of {FILLS} or an array, got {fill!r}")
        values = np.asarray(fill, dtype=np.float64)
        slab = list(self.shape)
        slab[axis] = k
        try:
            values = np.broadcast_to(values, slab)
        except ValueError:
            raise ValueError(
                f"fill for {self.name} must broadcast to the new slab of shape {tuple(slab)}, "
                f"got shape {values.shape}"
            ) from None
        if np.isnan(values).any() or (values < 0).any() or not np.isfinite(values).all():
            raise ValueError(f"fill for {self.name} must be finite and non-negative")
        return values

    def __repr__(self) -> str:
        names = ", ".join(v.name for v in self.variables)
        return f"{type(self).__name__}({self.name!r}, ({names}), shape={self.shape})"


class ConditionalFactor(Factor):
    """``P(child | parents)``, axis order ``(child, *parents)``; each column sums to 1.

    Args:
        child: the variable on axis 0.
        parents: the variables on axes 1..k-1.
        table: conditional probabilities. Optional when ``counts`` is given (then the table is the
            normalised counts).
        counts: optional Dirichlet counts of the table's shape, non-negative.
        normalise: if False (default) a table whose columns do not sum to 1 (within 1e-8) is refused;
            if True it is normalised.
        name: for error messages.
    """

    def __init__(
        self,
        child: Variable,
        parents: Sequence[Variable],
        table=None,
        counts=None,
        normalise: bool = False,
        name: str = "factor",
    ):
        variables = (child, *parents)
        self._counts = None
        if counts is not None:
            counts = _check_table(counts, variables, f"counts of {name}")
            self._counts = GrowableArray(counts)
            if table is None:
                table = normalise_columns(counts)
        if table is None:
            raise ValueError(f"{name}: give a table, counts, or both")
        table = _check_table(table, variables, f"table of {name}")
        sums = table.sum(axis=0)
        if normalise:
            table = normalise_columns(table)
        elif not np.all((np.abs(sums - 1.0) <= 1e-8) | (sums == 0.0)):
            worst = np.unravel_index(np.argmax(np.abs(sums - 1.0) * (sums != 0.0)), sums.shape)
            raise ValueError(
                f"table of {name}: columns must sum to 1 over axis 0 ({child.name}); column {worst} "
                f"sums to {sums[worst]:.6g} (pass normalise=True to normalise)"
            )
        super().__init__(variables, table, name)

    @property
    def child(self) -> Variable:
        return self.variables[0]

    @property
    def parents(self) -> tuple[Variable, ...]:
        return self.variables[1:]

    @property
    def counts(self) -> np.ndarray | None:
        """View of the Dirichlet counts, or None when the factor has none."""
        return None if self._counts is None else self._counts.array

    def learn(self, statistics: np.ndarray, lr: float = 1.0) -> None:
        """Add ``lr * statistics`` to the counts and renormalise the columns that changed.

        Args:
            statistics: expected sufficient statistics, shape of the table (e.g. ``q(child) (x) q(parent)``
                or a smoothed pairwise marginal), non-negative.
            lr: learning rate, >= 0.
        """
        if self._counts is None:
            raise ValueError(f"{self.name} has no Dirichlet counts to learn; create it with counts=")
        statistics = _check_table(statistics, self.variables, f"statistics for {self.name}")
        if not np.isfinite(lr) or lr < 0:
            raise ValueError(f"lr must be finite and >= 0, got {lr}")
        counts = self._counts.array
        counts += lr * statistics
        touched = statistics.sum(axis=0) > 0
        if touched.all():
            self.table[...] = normalise_columns(counts)
        elif touched.any():
            columns = np.nonzero(touched)
            self.table[(slice(None), *columns)] = normalise_columns(counts[(slice(None), *columns)])

    def learn_outer(self, child_belief: np.ndarray, *parent_beliefs: np.ndarray, lr: float = 1.0) -> None:
        """Learn from independent beliefs: ``counts += lr * q(child) (x) q(parent_1) (x) ...``.

        Only the columns where every parent belief is non-zero are touched (and renormalised), so a
        one-hot parent belief costs one column, not the whole table.
        """
        beliefs = (child_belief, *parent_beliefs)
        if len(beliefs) != len(self.variables):
            raise ValueError(f"{self.name} needs {len(self.variables)} beliefs, got {len(beliefs)}")
        beliefs = [np.asarray(b, dtype=np.float64) for b in beliefs]
        for b, v in zip(beliefs, self.variables):
            if b.shape != (v.num_states,):
                raise ValueError(f"belief over {v.name} has shape {b.shape}, expected ({v.num_states},)")
            if np.isnan(b).any() or (b < 0).any():
                raise ValueError(f"belief over {v.name} must be non-negative and not NaN")
        if self._counts is None:
            raise ValueError(f"{self.name} has no Dirichlet counts to learn; create it with counts=")
        if not np.isfinite(lr) or lr < 0:
            raise ValueError(f"lr must be finite and >= 0, got {lr}")
        support = [np.nonzero(b)[0] for b in beliefs[1:]]
        index = np.ix_(np.arange(beliefs[0].size), *support)
        block = beliefs[0]
        for b, s in zip(beliefs[1:], support):
            block = np.multiply.outer(block, b[s])
        counts = self._counts.array
        counts[index] += lr * block
        self.table[index] = normalise_columns(counts[index])

    def rescale_counts(self, total: float = 1.0) -> None:
        """Set every column's counts to its table times ``total`` (pymdp's ``dirichlet_like(table, scale)``):
        the posterior mean is kept, the accumulated evidence is forgotten. All-zero columns stay zero."""
        if self._counts is None:
            raise ValueError(f"{self.name} has no Dirichlet counts to rescale; create it with counts=")
        if not (np.isfinite(total) and total > 0):
            raise ValueError(f"total must be finite and > 0, got {total}")
        self._counts.array[...] = total * self.table

    def grow(self, axis: int, k: int, fill="zero") -> None:
        """Append ``k`` states on ``axis``; see the module docstring for what each fill means here.

        Cost: the new entries, plus a renormalisation of the new columns (parent axis) or of the whole
        table (child axis with a non-zero fill). Growing the child with ``"zero"`` touches nothing old.
        """
        target = self._counts if self._counts is not None else self._table
        target.grow(axis, k, self._fill_value(fill, axis, k))
        if self._counts is not None:
            self._table.grow(axis, k, 0.0)
        if axis == 0:
            if not (isinstance(fill, str) and fill == "zero"):
                self.table[...] = normalise_columns(target.array)
            elif self._counts is not None:
                self._table.array[-k:] = 0.0
            return
        slab = [slice(None)] * len(self.shape)
        slab[axis] = slice(self.shape[axis] - k, self.shape[axis])
        self.table[tuple(slab)] = normalise_columns(target.array[tuple(slab)])

    def _fill_value(self, fill, axis: int, k: int):
        if isinstance(fill, str) and fill == "uniform":
            source = (self._counts if self._counts is not None else self._table).array
            if axis == 0:
                return source.mean(axis=0, keepdims=True) if source.shape[0] else 1.0
            return 1.0 if self._counts is not None else 1.0 / max(self.shape[0], 1)
        return super()._fill_value(fill, axis, k)
