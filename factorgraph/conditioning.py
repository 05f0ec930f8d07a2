"""Exact inference above the clique limit: condition on a cutset and combine the subproblems.

When no elimination order fits ``max_clique_entries``, exact inference picks a **cutset** ``C`` of
variables and, for every joint state ``a`` of ``C`` that the evidence allows (each ``a_c`` with
``e_c(a_c) > 0``), solves the **subproblem** of the graph clamped to ``a``: every factor sliced at
``a`` (its axes on ``C`` removed), the other variables and their evidence unchanged. The clamped
graph is compiled once (:class:`Conditioning`, cached on the layout); each subproblem is only its
tables, gathered from the graph's, and is solved by the same exact solver
(:func:`factorgraph.exact.run_exact`) under the limit. A factor whose variables are all in ``C``
becomes a constant of the subproblem, and with the cutset's evidence gives its weight
``w_a = prod_{c in C} e_c(a_c) prod_{f within C} f(a)``.

With ``Z_a`` the subproblem's ``Z`` (sum) or its largest joint value (max) and ``(+)`` the semiring's
sum or max, the graph's answers combine the subproblems exactly:

- ``Z = (+)_a w_a Z_a``, computed in logs (log-sum-exp, or the max of the logs);
- a variable outside ``C``: its unnormalised (max-)marginal ``(+)_a w_a Z_a b_a(x)``, where the
  subproblem's belief ``b_a`` is rescaled to sum 1 (sum) or largest entry 1 (max), so that
  ``Z_a b_a`` is the subproblem's own unnormalised (max-)marginal; a cutset variable ``c``:
  ``(+)_{a: a_c = s} w_a Z_a`` at state ``s``; a factor: each subproblem's sliced factor belief,
  rescaled the same way, placed at the cutset's states ``a``; all normalised to sum 1 at the end;
- the MAP: the subproblem of largest ``w_a Z_a`` (the first on a tie), its assignment with ``a``.

**The cutset** (greedy, the w-cutset idea): first every variable that the evidence allows in one
state only (conditioning on it costs no subproblem; all but the last when every variable is observed,
so that the clamped graph keeps one); then, while the best order of the clamped graph
has a clique above the limit, the variable, among the :data:`CANDIDATES` of its largest clique that lie
in the most cliques above the limit, whose clamping leaves the least work
(its allowed states times the clique entries of the clamped graph's best order; then the least
largest clique, then the lowest index). Each trial runs the deterministic greedy orders of
:mod:`factorgraph.elimination` on the clamped interaction graph (no table allocated). Last, each
chosen variable (latest first) is dropped again if the clamped graph still fits without it.

The **work** of a conditioned solve, the number of subproblems times the clique entries of each, is
checked against a limit before any subproblem is solved; the refusal names the cutset, the
subproblem count and the entries of each.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .elimination import CliqueTree, EliminationConfig, fitting_clique_tree, greedy_order, interaction_graph
from .layout import FlatLayout, Problem, compile_layout
from .result import InferenceResult
from .schedule import forest
from .semiring import SUM, Semiring
from .variable import Variable

CANDIDATES = 6
"""Variables tried per step of the cutset search (each trial is one greedy order per heuristic)."""


@dataclass(frozen=True)
class _Slice:
    """A factor of the clamped graph, as :func:`~factorgraph.layout.compile_layout` reads one: its
    variables and a table of its shape (a zero-stride placeholder: each subproblem brings its tables)."""

    name: str
    variables: tuple[Variable, ...]
    table: np.ndarray


@dataclass(frozen=True, eq=False)
class Conditioning:
    """A cutset and the clamped graph compiled once for all its subproblems.

    Index arrays point into the conditioned problem's flat vectors (:mod:`factorgraph.layout`): for a
    joint cutset state ``a`` (``(K,)`` state indices), the subproblem's table vector is
    ``table_data[table_base + a @ table_stride]`` and its evidence ``evidence[evidence_index]``.

    Attributes:
        cutset: ``(K,)`` the conditioned variables, in the order they were chosen.
        allowed: per cutset variable, the states its evidence allows (``e > 0``), ascending.
        layout: the clamped graph: the other variables (in their order) and the sliced factors.
        variables: the clamped graph's variables; ``kept[i]`` is the graph index of ``variables[i]``.
        factors: the clamped graph's factors (the graph's, sliced; those within the cutset are constants).
        kept: ``(V - K,)`` the graph index of each variable of the clamped graph.
        table_base, table_stride: ``(T',)`` and ``(K, T')`` int64: the graph's table-vector entry of each
            clamped table entry at cutset state 0, and its step per state of each cutset variable.
        constant_base, constant_stride: ``(N,)`` and ``(K, N)``: the same for the factors within the cutset.
        evidence_index: ``(E',)`` the graph's belief-vector entry of each clamped belief entry.
        tree: the clamped graph's clique tree under the limit, None when it is a forest. The cutset's
            search runs the deterministic orders of ``elimination.heuristics``, which the clamped graph's
            own search runs first with the same ties, so one fits.
        largest_entries: the largest clique of the best deterministic order of the graph itself.
    """

    cutset: np.ndarray
    allowed: tuple[np.ndarray, ...]
    layout: FlatLayout
    variables: tuple[Variable, ...]
    factors: tuple[_Slice, ...]
    kept: np.ndarray
    table_base: np.ndarray
    table_stride: np.ndarray
    constant_base: np.ndarray
    constant_stride: np.ndarray
    evidence_index: np.ndarray
    tree: CliqueTree | None
    largest_entries: float

    @property
    def subproblems(self) -> int:
        """The number of joint cutset states the evidence allows."""
        return math.prod(len(states) for states in self.allowed)

    @property
    def subproblem_entries(self) -> float:
        """The clique entries of one subproblem (its tables' entries on a forest)."""
        return self.tree.total_entries if self.tree is not None else float(self.layout.num_table_entries)

    @property
    def work(self) -> float:
        """Subproblems times the entries of each."""
        return self.subproblems * self.subproblem_entries


def conditioning(problem: Problem, max_entries: int, elimination: EliminationConfig) -> Conditioning:
    """The cutset of ``problem`` under ``max_entries`` and its clamped graph, cached on the layout for
    the evidence's pattern of allowed states; ValueError when a variable alone has more states than
    ``max_entries`` (no cutset helps: every table over it is that large)."""
    layout = problem.layout
    key = ("conditioning", elimination, int(max_entries), (problem.evidence > 0).tobytes())
    if key not in layout.derived:
        largest = int(np.argmax(layout.num_states))
        if layout.num_states[largest] > max_entries:
            raise ValueError(
                f"variable {problem.variables[largest].name} has {layout.num_states[largest]} states, above "
                f"max_clique_entries={max_entries}: a table over it alone is larger; raise max_clique_entries")
        allowed = [np.flatnonzero(problem.evidence[layout.var_offset[v] : layout.var_offset[v + 1]] > 0)
                   for v in range(layout.num_variables)]
        cutset, largest_entries = _cutset(layout, [states.size for states in allowed], int(max_entries),
                                          elimination.heuristics)
        layout.derived[key] = _clamped(problem, cutset, allowed, int(max_entries), elimination, largest_entries)
    return layout.derived[key]


def solve_conditioned(
    problem: Problem,
    semiring: Semiring,
    max_entries: int,
    elimination: EliminationConfig,
    max_work: float,
    progress: Callable[[int, int], None] | None,
    solve: Callable[[Problem], InferenceResult],
) -> tuple[np.ndarray | None, tuple[np.ndarray, ...] | None, float, np.ndarray | None]:
    """Condition ``problem`` on its cutset, ``solve`` each subproblem, combine (module docstring).

    Returns the flat belief vector (each variable normalised to sum 1), the factor beliefs per shape
    group ``(B, *shape)`` (each normalised over its table), ``ln Z`` (sum) or ``ln max`` (max), ``-inf``
    when every subproblem is impossible (then None for the beliefs), and the MAP assignment ``(V,)`` under
    max (else None)."""
    plan = conditioning(problem, max_entries, elimination)
    if plan.work > max_work:
        names = ", ".join(problem.variables[v].name for v in plan.cutset[:12]) + (", ..." if plan.cutset.size > 12
                                                                               else "")
        raise ValueError(
            f"exact inference needs a clique table of {plan.largest_entries:.4g} entries, above "
            f"max_clique_entries={max_entries}; conditioning on {plan.cutset.size} variables ({names}) gives "
            f"{plan.subproblems:.4g} subproblems of {plan.subproblem_entries:.4g} clique entries each, "
            f"{plan.work:.4g} in all, above max_conditioned_entries={max_work:.4g}; use method='bp', or raise "
            "max_clique_entries or max_conditioned_entries")
    layout, clamped = problem.layout, plan.layout
    summing = semiring is SUM
    mixture = _Mixture(layout, summing)
    cut_offsets = layout.var_offset[plan.cutset]
    for done, states in enumerate(itertools.product(*plan.allowed), start=1):
        a = np.array(states, dtype=np.int64)
        constants = plan.constant_base + a @ plan.constant_stride
        with np.errstate(divide="ignore"):
            log_weight = float(np.sum(np.log(problem.evidence[cut_offsets + a])) +
                               np.sum(np.log(problem.table_data[constants])))
        if log_weight > -np.inf:
            entries = plan.table_base + a @ plan.table_stride
            result = solve(Problem(clamped, problem.table_data[entries], problem.evidence[plan.evidence_index],
                                   plan.variables, plan.factors))
            if result.possible:
                factor_beliefs = [batch.ravel() for batch in result.factor_beliefs]
                mixture.add(log_weight + result.log_z,
                            np.concatenate([plan.evidence_index, cut_offsets + a]),
                            np.concatenate([_rescaled(result.beliefs, clamped.var_offset, summing),
                                            np.ones(a.size)]),
                            np.concatenate([entries, constants]),
                            np.concatenate([_rescaled(np.concatenate([np.zeros(0), *factor_beliefs]),
                                                      _segment_ends(clamped), summing), np.ones(constants.size)]),
                            (a, result.assignment))
        if progress is not None:
            progress(done, plan.subproblems)
    if mixture.best is None:
        return None, None, -np.inf, None
    beliefs, factor_beliefs, log_scale = mixture.normalised()
    assignment = None
    if not summing:
        a, inner = mixture.best[1]
        assignment = np.empty(layout.num_variables, dtype=np.int64)
        assignment[plan.cutset], assignment[plan.kept] = a, inner
    return beliefs, layout.batches(factor_beliefs), log_scale, assignment


class _Mixture:
    """The running combination of subproblems (module docstring), every term divided by the largest
    ``w_a Z_a`` so far (``exp(reference)``), so that none over- or underflows.

    Attributes:
        beliefs: the graph's flat belief vector, unnormalised, over ``exp(reference)``.
        factor_beliefs: a flat table vector of the graph's factor beliefs, likewise.
        total: ``(+)_a w_a Z_a`` over ``exp(reference)``.
        best: ``(ln w_a Z_a, what was given with it)`` of the largest term so far (the first on a tie).
    """

    def __init__(self, layout: FlatLayout, summing: bool):
        self.layout, self.summing = layout, summing
        self.combine = np.add if summing else np.maximum
        self.beliefs = np.zeros(layout.num_belief_entries)
        self.factor_beliefs = np.zeros(layout.num_table_entries)
        self.reference, self.total, self.best = -np.inf, 0.0, None

    def add(self, log_value: float, belief_entries: np.ndarray, beliefs: np.ndarray, table_entries: np.ndarray,
            factor_beliefs: np.ndarray, tag) -> None:
        """Add ``exp(log_value)`` times ``beliefs`` at ``belief_entries`` and ``factor_beliefs`` at
        ``table_entries`` (distinct entries each), and to the total; ``tag`` is kept with the best term."""
        if log_value > self.reference:
            rescale = math.exp(self.reference - log_value)
            self.beliefs *= rescale
            self.factor_beliefs *= rescale
            self.total *= rescale
            self.reference = log_value
        scale = math.exp(log_value - self.reference)
        self.total = self.total + scale if self.summing else max(self.total, scale)
        if self.best is None or log_value > self.best[0]:
            self.best = (log_value, tag)
        self.beliefs[belief_entries] = self.combine(self.beliefs[belief_entries], scale * beliefs)
        self.factor_beliefs[table_entries] = self.combine(self.factor_beliefs[table_entries], scale * factor_beliefs)

    def normalised(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The beliefs (each variable's summing to 1), the factor beliefs (each factor's summing to 1) and
        ``ln`` of the total; needs a term."""
        layout = self.layout
        beliefs = self.beliefs / np.repeat(np.add.reduceat(self.beliefs, layout.var_offset[:-1]), layout.num_states)
        ends = _segment_ends(layout)
        factor_beliefs = self.factor_beliefs / np.repeat(np.add.reduceat(self.factor_beliefs, ends[:-1]), np.diff(ends))
        return beliefs, factor_beliefs, self.reference + math.log(self.total)


def _segment_ends(layout: FlatLayout) -> np.ndarray:
    """The table-vector start of each table and the vector's length: ``(F + 1,)``."""
    return np.append(layout.table_segments, layout.num_table_entries)


def _rescaled(flat: np.ndarray, offsets: np.ndarray, summing: bool) -> np.ndarray:
    """``flat`` with each segment ``[offsets[i], offsets[i + 1])`` divided by its sum (sum) or largest
    entry (max); the beliefs a solve returns already sum to 1, so only max rescales."""
    if summing:
        return flat
    top = np.maximum.reduceat(flat, offsets[:-1])
    return flat / np.repeat(np.where(top > 0, top, 1.0), np.diff(offsets))


def _cutset(layout: FlatLayout, allowed: Sequence[int], max_entries: int,
            heuristics: Sequence[str]) -> tuple[list[int], float]:
    """The greedy cutset (module docstring) and the largest clique of the graph's own best order."""
    adjacency = interaction_graph(layout)
    states = [int(s) for s in layout.num_states]
    largest = float(_best_order(adjacency, states, set(), heuristics).cost[0])
    cutset = [v for v in range(layout.num_variables) if allowed[v] == 1][: layout.num_variables - 1]
    run = _best_order(adjacency, states, set(cutset), heuristics)
    while run.cost[0] > max_entries:
        over = [clique for clique, entries in zip(run.cliques, run.entries) if entries > max_entries]
        lying = np.bincount(np.concatenate(over), minlength=len(states))
        widest = run.cliques[int(np.argmax(run.entries))]
        trials = []
        for c in sorted(widest, key=lambda u: (-lying[u], u))[:CANDIDATES]:
            trial = _best_order(adjacency, states, set(cutset) | {c}, heuristics)
            trials.append(((allowed[c] * trial.cost[1], trial.cost[0], c), trial))
        (_, _, chosen), run = min(trials, key=lambda pair: pair[0])
        cutset.append(chosen)
    free = sum(1 for v in cutset if allowed[v] == 1)
    for v in reversed(cutset[free:]):
        without = set(cutset) - {v}
        if _best_order(adjacency, states, without, heuristics).cost[0] <= max_entries:
            cutset.remove(v)
    return cutset, largest


def _best_order(adjacency: Sequence[set[int]], states: Sequence[int], clamped: set[int], heuristics: Sequence[str]):
    """The deterministic greedy run of least cost on the graph with ``clamped`` removed (each a lone
    one-state variable: its clique costs one entry)."""
    reduced = [set() if v in clamped else neighbours - clamped for v, neighbours in enumerate(adjacency)]
    counts = [1 if v in clamped else s for v, s in enumerate(states)]
    runs = [greedy_order(reduced, counts, heuristic) for heuristic in heuristics]
    return min(runs, key=lambda run: run.cost)


def _clamped(problem: Problem, cutset: list[int], allowed: list[np.ndarray], max_entries: int,
             elimination: EliminationConfig, largest_entries: float) -> Conditioning:
    """Compile the graph clamped on ``cutset`` and the index arrays of its subproblems."""
    layout = problem.layout
    position = {v: k for k, v in enumerate(cutset)}
    kept = np.array([v for v in range(layout.num_variables) if v not in position], dtype=np.int64)
    renamed = {int(v): i for i, v in enumerate(kept)}
    variables = tuple(Variable(problem.variables[v].name, int(layout.num_states[v]), i) for i, v in enumerate(kept))
    slices, pieces, constants = [], [], []
    for group in layout.groups:
        strides = [math.prod(group.shape[j + 1 :]) for j in range(group.arity)]
        for slot, f in enumerate(group.factors.tolist()):
            scope = group.variables[slot].tolist()
            start = int(layout.factor_table_offset[f])
            cut = np.zeros(len(cutset), dtype=np.int64)
            for j, u in enumerate(scope):
                if u in position:
                    cut[position[u]] = strides[j]
            axes = [j for j, u in enumerate(scope) if u not in position]
            if not axes:
                constants.append((start, cut))
                continue
            shape = tuple(group.shape[j] for j in axes)
            slices.append(_Slice(problem.factors[f].name, tuple(variables[renamed[scope[j]]] for j in axes),
                                 np.broadcast_to(0.0, shape)))
            entries = start + np.array([strides[j] for j in axes]) @ np.indices(shape).reshape(len(axes), -1)
            pieces.append((entries, cut))
    clamped = compile_layout(variables, slices)
    table_base = np.empty(clamped.num_table_entries, dtype=np.int64)
    table_stride = np.empty((len(cutset), clamped.num_table_entries), dtype=np.int64)
    for f, (entries, cut) in enumerate(pieces):
        start = int(clamped.factor_table_offset[f])
        table_base[start : start + entries.size] = entries
        table_stride[:, start : start + entries.size] = cut[:, None]
    constant_base = np.array([start for start, _ in constants], dtype=np.int64)
    constant_stride = (np.stack([cut for _, cut in constants], axis=1) if constants
                       else np.zeros((len(cutset), 0), dtype=np.int64))
    evidence_index = np.concatenate([np.arange(layout.var_offset[v], layout.var_offset[v + 1]) for v in kept])
    names = [v.name for v in variables]
    tree = None if forest(clamped) is not None else fitting_clique_tree(clamped, elimination, max_entries, names)
    return Conditioning(np.array(cutset, dtype=np.int64), tuple(allowed[v] for v in cutset), clamped, variables,
                        tuple(slices), kept, table_base, table_stride, constant_base, constant_stride,
                        evidence_index.astype(np.int64), tree, largest_entries)
