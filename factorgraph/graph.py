"""A discrete factor graph that can grow, with one entry point to every inference algorithm.

Build it with :meth:`FactorGraph.add_variable`, :meth:`~FactorGraph.add_factor` (or
:meth:`~FactorGraph.add_factors`, many of one shape at once) and :meth:`~FactorGraph.add_conditional`; add evidence with :meth:`~FactorGraph.observe`; grow a
variable with :meth:`~FactorGraph.grow`; run inference with :meth:`~FactorGraph.infer`.

The graph is compiled into a :class:`~factorgraph.layout.FlatLayout` on first inference; the layout
is cached and rebuilt after the structure changes (a variable or factor added, a variable grown).
Tables are read (and checked: finite, non-negative) at every ``infer``, so learning
(``ConditionalFactor.learn``) or any edit between two calls is always seen; grow a variable
through :meth:`FactorGraph.grow`, never through ``Factor.grow``. The flat evidence vector is
cached until the evidence or the structure changes.

Wherever a variable or factor is expected, its handle or its name is accepted.
"""

from __future__ import annotations

import gc
from collections.abc import Mapping, Sequence
from contextlib import contextmanager

import numpy as np

from .elimination import CliqueTree, EliminationConfig, clique_tree
from .evidence import as_evidence, flat_evidence
from .factor import FILLS, AxisFills, ConditionalFactor, Factor, checked_batch as _checked_batch
from .inference import make_config, run
from .layout import FlatLayout, Problem, compile_layout
from .result import InferenceResult
from .sparse import SparseConditionalFactor
from .variable import Variable


@contextmanager
def _collector_paused():
    """Pause the cyclic garbage collector (if it runs) for the block, and restore it."""
    running = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if running:
            gc.enable()


class FactorGraph:
    """Variables, factors over them, and evidence."""

    def __init__(self):
        self._variables: list[Variable] = []
        self._variable_by_name: dict[str, Variable] = {}
        self._factors: list[Factor] = []
        self._factor_by_name: dict[str, Factor] = {}
        self._factors_of: list[list[Factor]] = []
        self._evidence: dict[int, np.ndarray] = {}
        self._layout: FlatLayout | None = None
        self._flat_evidence: np.ndarray | None = None

    @property
    def variables(self) -> tuple[Variable, ...]:
        """All variables, by index."""
        return tuple(self._variables)

    @property
    def factors(self) -> tuple[Factor, ...]:
        """All factors, in order of addition."""
        return tuple(self._factors)

    def add_variable(self, name: str, num_states: int) -> Variable:
        """Add a variable with ``num_states >= 1`` states; ``name`` must be new. Returns its handle."""
        if not isinstance(name, str) or not name:
            raise TypeError(f"name must be a non-empty string, got {name!r}")
        if name in self._variable_by_name:
            raise ValueError(f"name: a variable named {name!r} already exists")
        if isinstance(num_states, (bool, np.bool_)) or not isinstance(num_states, (int, np.integer)):
            raise TypeError(f"num_states must be an integer, got {num_states!r}")
        if num_states < 1:
            raise ValueError(f"num_states must be >= 1, got {num_states}")
        variable = Variable(name, int(num_states), len(self._variables))
        self._variables.append(variable)
        self._variable_by_name[name] = variable
        self._factors_of.append([])
        self._structure_changed()
        return variable

    def add_factor(self, variables: Sequence[Variable | str], table, name: str | None = None) -> Factor:
        """Add a factor over ``variables`` (axis ``i`` of ``table`` indexes ``variables[i]``).

        ``table`` is non-negative, linear space, of shape ``tuple(v.num_states for v in variables)``.
        ``name`` defaults to ``"f(x,y)"`` (with a ``#n`` suffix if taken).
        """
        if isinstance(variables, (Variable, str)) or not isinstance(variables, Sequence) or not variables:
            raise TypeError(f"variables must be a non-empty sequence of Variables or names, got {variables!r}")
        handles = tuple(self._resolve(v, "variables") for v in variables)
        name = self._factor_name(name, "f(" + ",".join(v.name for v in handles) + ")")
        return self._register(Factor(handles, table, name))

    def add_factors(self, variables, tables, names: Sequence[str] | None = None) -> list[Factor]:
        """Add ``B`` factors of one shape at once: the batch construction path, tables checked in one pass.

        Args:
            variables: ``(B, k)`` integer variable indices, or ``B`` sequences of ``k`` Variables or
                names; factor ``b`` is over ``variables[b]``, and every factor has the same shape.
            tables: ``(B, d_0, ..., d_{k-1})``, one table per factor, or ``(d_0, ..., d_{k-1})``, a table
                each factor gets its own copy of; non-negative, finite, linear space.
            names: ``B`` new names; by default each takes the :meth:`add_factor` default name.

        Returns the factors, in order: the same graph as ``B`` calls of :meth:`add_factor`. Nothing is
        added when an input is bad. The factors' tables are rows of one copy of ``tables``; Python's
        cyclic garbage collector is paused during the call (the objects it creates form no cycle, and
        the collector's passes over a growing heap cost more than creating them).
        """
        with _collector_paused():
            return self._add_factors(variables, tables, names)

    def _add_factors(self, variables, tables, names: Sequence[str] | None) -> list[Factor]:
        scopes, index = self._scopes(variables)
        if not scopes:
            return []
        shape = tuple(v.num_states for v in scopes[0])
        states = self._num_states()[index]
        wrong = np.nonzero(np.any(states != np.array(shape), axis=1))[0]
        if wrong.size:
            found = tuple(int(d) for d in states[wrong[0]])
            raise ValueError(f"variables: factor {int(wrong[0])} has shape {found}, factor 0 has {shape}; "
                             "add_factors takes factors of one shape")
        stacked = _checked_batch(tables, len(scopes), shape)
        if names is None:
            labels = np.array([v.name for v in self._variables], dtype=object)[index]
            names = self._default_names(["f(" + ",".join(row) + ")" for row in labels.tolist()])
        else:
            names = list(names)
            if len(names) != len(scopes):
                raise ValueError(f"names: {len(names)} names for {len(scopes)} factors")
            if len(set(names)) != len(names):
                raise ValueError("names: two factors of the batch share a name")
            for name in names:
                self._factor_name(name, name)
        owned = np.array(stacked)
        factors = [Factor.from_checked(scope, table, name) for scope, table, name in zip(scopes, owned, names)]
        self._factors.extend(factors)
        self._factor_by_name.update(zip(names, factors))
        distinct = np.all(np.sort(index, axis=1)[:, 1:] != np.sort(index, axis=1)[:, :-1], axis=1).tolist()
        factors_of = self._factors_of
        for factor, row, plain in zip(factors, index.tolist(), distinct):
            for v in row if plain else dict.fromkeys(row):
                factors_of[v].append(factor)
        self._structure_changed()
        return factors

    def add_conditional(
        self,
        child: Variable | str,
        parents: Sequence[Variable | str],
        table=None,
        counts=None,
        normalise: bool = False,
        name: str | None = None,
    ) -> ConditionalFactor:
        """Add ``P(child | parents)``, axis order ``(child, *parents)``.

        ``table``, ``counts`` and ``normalise`` are those of :class:`~factorgraph.factor.ConditionalFactor`.

        ``name`` defaults to ``"P(x|y,z)"`` (with a ``#n`` suffix if taken).
        """
        if isinstance(parents, (Variable, str)) or not isinstance(parents, Sequence):
            raise TypeError(f"parents must be a sequence of Variables or names, got {parents!r}")
        child = self._resolve(child, "child")
        parents = tuple(self._resolve(p, "parents") for p in parents)
        given = "|" + ",".join(p.name for p in parents) if parents else ""
        name = self._factor_name(name, f"P({child.name}{given})")
        return self._register(ConditionalFactor(child, parents, table, counts, normalise, name))

    def add(self, factor: Factor | SparseConditionalFactor) -> Factor | SparseConditionalFactor:
        """Add a factor built outside the graph (e.g. a :class:`~factorgraph.sparse.SparseConditionalFactor`
        restored from saved slots) over this graph's variables; its name must be new. Returns it.

        A sparse factor grows with its variables like any factor; message passing (:meth:`infer`) needs
        dense tables and refuses a graph that holds one.
        """
        if not isinstance(factor, (Factor, SparseConditionalFactor)):
            raise TypeError(f"factor must be a Factor or SparseConditionalFactor, got {type(factor).__name__}")
        for v in factor.variables:
            self._resolve(v, "factor.variables")
        expected = tuple(v.num_states for v in factor.variables)
        if factor.shape != expected:
            raise ValueError(f"factor {factor.name!r} has shape {factor.shape}, its variables have {expected}")
        self._factor_name(factor.name, factor.name)
        return self._register(factor)

    def variable(self, name: str) -> Variable:
        """The variable called ``name``."""
        return self._resolve(name, "name")

    def factor(self, name: str) -> Factor:
        """The factor called ``name``."""
        if name not in self._factor_by_name:
            raise ValueError(f"name: no factor named {name!r}")
        return self._factor_by_name[name]

    def factors_of(self, variable: Variable | str) -> tuple[Factor, ...]:
        """The factors that touch ``variable``, in order of addition."""
        return tuple(self._factors_of[self._resolve(variable, "variable").index])

    def observe(self, variable: Variable | str, value) -> None:
        """Clamp ``variable`` to state ``value`` (an int), or give soft evidence (a likelihood vector).

        A likelihood is non-negative, finite, not all zero, of shape ``(num_states,)``; its scale
        enters ``log_z``. Replaces earlier evidence on the variable. See :mod:`factorgraph.evidence`.
        """
        variable = self._resolve(variable, "variable")
        self._evidence[variable.index] = as_evidence(variable, value)
        self._flat_evidence = None

    def evidence(self, variable: Variable | str) -> np.ndarray | None:
        """A copy of the evidence vector on ``variable``, or None when it is unobserved."""
        vector = self._evidence.get(self._resolve(variable, "variable").index)
        return None if vector is None else vector.copy()

    def clear_evidence(self, variable: Variable | str | None = None) -> None:
        """Remove the evidence on ``variable``, or on every variable when it is None."""
        if variable is None:
            self._evidence.clear()
        else:
            self._evidence.pop(self._resolve(variable, "variable").index, None)
        self._flat_evidence = None

    def grow(self, variable: Variable | str, k: int, fill="zero") -> None:
        """Give ``variable`` ``k`` more states, padding every factor that touches it.

        Args:
            variable: the variable (its ``num_states`` grows by ``k``).
            k: number of new states, >= 1.
            fill: what the new table entries hold (see :mod:`factorgraph.factor`): ``"zero"`` (new
                states carry no mass, every existing belief is unchanged), ``"uniform"``, an array
                broadcastable to the new slab, an :class:`~factorgraph.factor.AxisFills` (one fill per
                axis, for a factor holding the variable on several axes), or a dict
                ``{factor name: fill}`` for per-factor fills, factors missing from it taking ``"zero"``.

        Evidence on the variable is padded with zeros (:mod:`factorgraph.evidence`). Every fill is
        checked before anything changes, so a bad fill leaves the graph as it was.
        """
        variable = self._resolve(variable, "variable")
        if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)):
            raise TypeError(f"k must be an integer number of states, got {k!r}")
        if k < 1:
            raise ValueError(f"k must be >= 1 (states to add), got {k}")
        factors = self._factors_of[variable.index]
        fills = self._fills(variable, factors, fill)
        for factor in factors:
            self._check_fill(factor, variable, k, fills[factor.name])
        for factor in factors:
            for axis, axis_fill in zip(factor.axes_of(variable), self._axis_fills(factor, variable, fills[factor.name])):
                factor.grow(axis, k, axis_fill)
        variable.num_states += k
        if variable.index in self._evidence:
            self._evidence[variable.index] = np.concatenate([self._evidence[variable.index], np.zeros(k)])
        self._structure_changed()

    def compile(self) -> FlatLayout:
        """The flat layout of the current structure (cached until the structure changes)."""
        if self._layout is None:
            sparse = [f.name for f in self._factors if not isinstance(f, Factor)]
            if sparse:
                raise ValueError(f"message passing needs dense tables; sparse factors {sparse} are in the graph")
            self._layout = compile_layout(self._variables, self._factors)
        return self._layout

    def clique_tree(self, elimination: EliminationConfig = EliminationConfig()) -> CliqueTree:
        """The clique tree ``infer("exact", elimination=elimination)`` runs on, and its predicted size,
        with no table allocated: ``largest_clique`` (variables), ``largest_clique_entries``,
        ``total_entries`` and ``predicted_bytes`` (the peak of the tables exact inference holds).
        On a forest, exact inference passes messages only and allocates none of these tables."""
        if not self._variables:
            raise ValueError("the graph has no variables to eliminate")
        return clique_tree(self.compile(), elimination)

    def infer(self, method: str, **options) -> InferenceResult:
        """Run an inference algorithm and return its result.

        Args:
            method: ``"exact"`` (any graph: two-pass belief propagation on a forest, else a junction
                tree, on a cutset's subproblems when a clique table would exceed ``max_clique_entries``),
                ``"bp"`` / ``"loopy"`` (loopy belief propagation), or ``"meanfield"``.
            options: the fields of the method's options dataclass (:mod:`factorgraph.inference`):
                ``semiring``, ``max_clique_entries``, ``max_conditioned_entries``, ``progress``,
                ``elimination`` for exact; ``semiring``, ``schedule``, ``damping``, ``max_iters``, ``tol``
                for loopy; ``max_iters``, ``tol``, ``log_floor`` for mean field.
        """
        config = make_config(method, options)
        if not self._variables:
            raise ValueError("the graph has no variables to infer")
        layout = self.compile()
        if self._flat_evidence is None:
            self._flat_evidence = flat_evidence(layout, self._evidence)
        tables = layout.load_tables()
        self._check_tables(layout, tables)
        problem = Problem(
            layout=layout,
            table_data=tables,
            evidence=self._flat_evidence,
            variables=tuple(self._variables),
            factors=tuple(self._factors),
        )
        return run(problem, config)

    def _check_tables(self, layout: FlatLayout, tables: np.ndarray) -> None:
        """ValueError naming the first factor whose table (edited in place) holds NaN, inf or a negative.

        ``tables`` is the flat table vector; the common case (every entry fine) is two passes over it."""
        if np.isfinite(tables).all() and (tables >= 0).all():
            return
        entry = int(np.argmax(~(np.isfinite(tables) & (tables >= 0))))
        segment = int(np.searchsorted(layout.table_segments, entry, side="right")) - 1
        factor = np.concatenate([group.factors for group in layout.groups])[segment]
        found = "NaN or infinite" if not np.isfinite(tables[entry]) else "negative"
        name = self._factors[factor].name
        raise ValueError(f"table of {name} holds {found} entries (changed in place?); "
                         "tables must be finite and non-negative")

    def _scopes(self, variables) -> tuple[list[tuple[Variable, ...]], np.ndarray]:
        """The handles of each factor's variables and their ``(B, k)`` indices, from a ``(B, k)`` index
        array or from ``B`` sequences of ``k`` handles or names."""
        if isinstance(variables, np.ndarray) and np.issubdtype(variables.dtype, np.integer):
            if variables.ndim != 2 or variables.shape[1] == 0:
                raise ValueError(f"variables: an index array must have shape (B, k) with k >= 1, got {variables.shape}")
            if variables.size and (variables.min() < 0 or variables.max() >= len(self._variables)):
                raise ValueError(f"variables: indices must be in [0, {len(self._variables)})")
            index = variables.astype(np.int64)
            handles = np.empty(len(self._variables), dtype=object)
            handles[:] = self._variables
            return list(zip(*(handles[index[:, j]] for j in range(index.shape[1])))), index
        if isinstance(variables, (str, np.ndarray)) or not isinstance(variables, Sequence):
            raise TypeError(f"variables must be a (B, k) integer array or a sequence of scopes, got {variables!r}")
        scopes = []
        for scope in variables:
            if isinstance(scope, (Variable, str)) or not isinstance(scope, Sequence) or not scope:
                raise TypeError(f"variables: each scope must be a non-empty sequence of Variables or names, got {scope!r}")
            scopes.append(tuple(self._resolve(v, "variables") for v in scope))
        if len({len(scope) for scope in scopes}) > 1:
            raise ValueError("variables: add_factors takes factors of one shape; the scopes differ in length")
        index = np.array([[v.index for v in scope] for scope in scopes], dtype=np.int64)
        return scopes, index.reshape(len(scopes), len(scopes[0]) if scopes else 0)

    def _num_states(self) -> np.ndarray:
        """``(V,)`` the number of states of each variable."""
        return np.fromiter((v.num_states for v in self._variables), dtype=np.int64, count=len(self._variables))

    def _default_names(self, defaults: list[str]) -> list[str]:
        """The names ``B`` calls of :meth:`add_factor` would give, one after another, from these defaults."""
        taken, names = set(), []
        for default in defaults:
            name, n = default, 1
            while name in self._factor_by_name or name in taken:
                name, n = f"{default}#{n}", n + 1
            taken.add(name)
            names.append(name)
        return names

    def _resolve(self, variable, argument: str) -> Variable:
        if isinstance(variable, Variable):
            index = variable.index
            if index < len(self._variables) and self._variables[index] is variable:
                return variable
            raise ValueError(f"{argument}: {variable!r} is not a variable of this graph")
        if isinstance(variable, str):
            if variable in self._variable_by_name:
                return self._variable_by_name[variable]
            raise ValueError(f"{argument}: no variable named {variable!r}")
        raise TypeError(f"{argument} must be a Variable or a variable name, got {type(variable).__name__}")

    def _factor_name(self, name: str | None, default: str) -> str:
        if name is None:
            name, n = default, 1
            while name in self._factor_by_name:
                name, n = f"{default}#{n}", n + 1
            return name
        if not isinstance(name, str) or not name:
            raise TypeError(f"name must be a non-empty string, got {name!r}")
        if name in self._factor_by_name:
            raise ValueError(f"name: a factor named {name!r} already exists")
        return name

    def _register(self, factor: Factor | SparseConditionalFactor):
        self._factors.append(factor)
        self._factor_by_name[factor.name] = factor
        for v in dict.fromkeys(factor.variables):
            self._factors_of[v.index].append(factor)
        self._structure_changed()
        return factor

    def _structure_changed(self) -> None:
        self._layout = None
        self._flat_evidence = None

    @staticmethod
    def _fills(variable: Variable, factors: list[Factor], fill) -> dict[str, object]:
        if not isinstance(fill, Mapping):
            return {factor.name: fill for factor in factors}
        touching = {factor.name for factor in factors}
        unknown = sorted(set(fill) - touching)
        if unknown:
            raise ValueError(
                f"fill names factors {unknown} that do not touch {variable.name}; they are {sorted(touching)}"
            )
        return {factor.name: fill.get(factor.name, "zero") for factor in factors}

    @staticmethod
    def _axis_fills(factor, variable: Variable, fill) -> list:
        """The fill of each axis of ``factor`` that holds ``variable``, in axis order."""
        axes = factor.axes_of(variable)
        if not isinstance(fill, AxisFills):
            return [fill] * len(axes)
        if len(fill) != len(axes):
            raise ValueError(f"fill for {factor.name}: AxisFills has {len(fill)} fills, but {variable.name} "
                             f"is on {len(axes)} axes {axes} of it")
        return list(fill)

    @classmethod
    def _check_fill(cls, factor: Factor, variable: Variable, k: int, fill) -> None:
        shape = list(factor.shape)
        for axis, axis_fill in zip(factor.axes_of(variable), cls._axis_fills(factor, variable, fill)):
            cls._check_axis_fill(factor, axis, shape, k, axis_fill)
            shape[axis] += k

    @staticmethod
    def _check_axis_fill(factor: Factor, axis: int, shape: list[int], k: int, fill) -> None:
        if isinstance(fill, str):
            if fill not in FILLS:
                raise ValueError(f"fill for {factor.name} must be one of {FILLS} or an array, got {fill!r}")
            return
        values = np.asarray(fill)
        if not (np.issubdtype(values.dtype, np.floating) or np.issubdtype(values.dtype, np.integer)):
            raise TypeError(f"fill for {factor.name} must be {FILLS}, an array or a dict, got {fill!r}")
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise ValueError(f"fill for {factor.name} must be finite and non-negative")
        slab = shape.copy()
        slab[axis] = k
        try:
            fits = np.broadcast_shapes(values.shape, tuple(slab)) == tuple(slab)
        except ValueError:
            fits = False
        if not fits:
            raise ValueError(
                f"fill for {factor.name} must broadcast to the new slab of shape {tuple(slab)}, "
                f"got shape {values.shape}"
            )
