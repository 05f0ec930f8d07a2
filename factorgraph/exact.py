"""Exact inference on any graph: two passes over a clique tree (:mod:`factorgraph.elimination`).

On a forest the clique tree is the graph itself: :func:`run_exact` then runs belief propagation's two
passes (:func:`factorgraph.bp.run_forest`, one compiled call), which are exact there.

Each clique ``i`` holds a table over its variables (axis ``j`` indexes ``cliques[i][j]``, linear
space): the product of the tables of the factors that live in it and of the evidence of its own
variable ``order[i]``.

- Upward, in elimination order: ``psi_i`` = the clique's table times the messages of its children;
  its message to the parent eliminates ``order[i]`` (axis 0) by the semiring's sum or max. Every
  factor table, evidence vector, ``psi`` and message is divided by its largest entry and the logarithms
  of those scales add up to ``ln Z`` (sum) or ``ln max`` (max), so no product over- or underflows
  however large or small the (finite) tables.
- Downward, in reverse order: the belief of a root is ``psi``; a child's belief is its ``psi`` times the
  parent's belief eliminated onto the separator, divided by the child's own upward message (0 where
  that message is 0: there the child's ``psi`` is 0 too, so the quotient's value never matters).
- Max-product decodes in reverse elimination order: ``order[i]`` takes the first maximiser of
  ``psi_i`` with its separator fixed at the states already chosen, so the assignment is a true
  argmax of the joint even when several states tie.

When no order fits ``max_clique_entries``, :mod:`factorgraph.conditioning` clamps a cutset, solves each
clamped subproblem here under the limit, and combines them exactly.

``possible`` is False exactly when the joint is zero everywhere (``Z = 0``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .bp import run_forest
from .decode import log_joint
from .conditioning import solve_conditioned
from .elimination import CliqueTree, EliminationConfig, clique_tree_within, factor_scopes
from .layout import Problem
from .result import InferenceResult
from .schedule import forest
from .semiring import SUM, Semiring, as_semiring

MAX_CLIQUE_ENTRIES = 2**25
"""Default largest clique table, in entries (2**25 float64 = 256 MiB; two tables per clique are held)."""


MAX_CONDITIONED_ENTRIES = 2.0**40
"""Default limit of a conditioned solve's work: subproblems times the clique entries of each (about 1.1e12;
at the 1e7 to 1e8 entries per second exact inference runs at, hours to a day)."""


@dataclass(frozen=True)
class ExactConfig:
    """Options of exact inference (``infer("exact")``).

    Attributes:
        semiring: ``"sum"`` (marginals, log Z) or ``"max"`` (max-marginals, MAP).
        max_clique_entries: the largest clique table allowed, in entries. When no order fits it, exact
            inference conditions on a cutset (:mod:`factorgraph.conditioning`) and solves one subproblem,
            under the limit, per joint state of the cutset. A forest builds no clique table (its two
            passes hold messages only), so the limit does not apply to it.
        max_conditioned_entries: the largest work a conditioned solve may take, in entries: the number
            of subproblems times the clique entries of each. Above it, ValueError naming the cutset,
            the subproblem count and the entries of each, before any subproblem is solved.
        progress: called as ``progress(done, total)`` after each subproblem of a conditioned solve (the
            callback convention of the project's sweeps); None for silence. Not called otherwise.
        elimination: how the elimination order is searched (the heuristics and their restarts).
    """

    semiring: str | Semiring = "sum"
    max_clique_entries: int = MAX_CLIQUE_ENTRIES
    max_conditioned_entries: float = MAX_CONDITIONED_ENTRIES
    progress: Callable[[int, int], None] | None = None
    elimination: EliminationConfig = EliminationConfig()

    def __post_init__(self):
        object.__setattr__(self, "semiring", as_semiring(self.semiring))
        entries = self.max_clique_entries
        if isinstance(entries, bool) or not isinstance(entries, (int, np.integer)) or entries < 1:
            raise ValueError(f"max_clique_entries must be an integer >= 1, got {entries!r}")
        work = self.max_conditioned_entries
        if isinstance(work, bool) or not isinstance(work, (int, float, np.integer, np.floating)) or not work > 0:
            raise ValueError(f"max_conditioned_entries must be a number > 0, got {work!r}")
        if self.progress is not None and not callable(self.progress):
            raise TypeError(f"progress must be a callable progress(done, total) or None, got {self.progress!r}")
        if not isinstance(self.elimination, EliminationConfig):
            raise TypeError(f"elimination must be an EliminationConfig, got {self.elimination!r}")


def run_exact(problem: Problem, config: ExactConfig) -> InferenceResult:
    """Exact marginals and ``ln Z`` (sum) or max-marginals and the MAP assignment (max): two passes on
    a forest, a junction tree when an order fits ``max_clique_entries``, else conditioning on a cutset."""
    layout = problem.layout
    if forest(layout) is not None:
        return run_forest(problem, config.semiring)
    tree = clique_tree_within(layout, config.elimination, config.max_clique_entries)
    if tree is None:
        combined = solve_conditioned(problem, config.semiring, config.max_clique_entries, config.elimination,
                                     config.max_conditioned_entries, config.progress,
                                     lambda subproblem: run_exact(subproblem, config))
        return exact_result(problem, config.semiring, *combined)
    reduce = np.sum if config.semiring is SUM else np.max
    psi, upward, log_scale = _upward(problem, tree, reduce)
    if not np.isfinite(log_scale):
        return exact_result(problem, config.semiring, None, None, log_scale, None)
    cliques = _downward(tree, psi, upward, reduce)
    assignment = _decode(tree, psi) if config.semiring is not SUM else None
    return exact_result(problem, config.semiring, _variable_beliefs(problem, tree, cliques, reduce),
                        _factor_beliefs(problem, tree, cliques, reduce), log_scale, assignment)


def exact_result(problem: Problem, semiring: Semiring, beliefs: np.ndarray | None,
                 factor_beliefs: tuple[np.ndarray, ...] | None, log_scale: float,
                 assignment: np.ndarray | None) -> InferenceResult:
    """The result of an exact solve: ``log_scale`` is ``ln Z`` (sum) or ``ln max`` (max), ``-inf`` when
    ``Z = 0`` (then the beliefs and assignment are not read: zeros and ``-1`` are returned). Under max,
    ``log_z`` is the log joint of ``assignment``, the MAP."""
    layout = problem.layout
    possible = bool(np.isfinite(log_scale))
    if not possible:
        beliefs = np.zeros(layout.num_belief_entries)
        factor_beliefs = tuple(np.zeros((group.size, *group.shape)) for group in layout.groups)
    common = dict(
        method="exact",
        semiring=semiring,
        problem=problem,
        beliefs=beliefs,
        factor_beliefs=factor_beliefs,
        converged=True,
        iterations=1,
        max_change=0.0,
        possible=possible,
    )
    if semiring is SUM:
        return InferenceResult(log_z=log_scale, free_energy=-log_scale, **common)
    if not possible:
        return InferenceResult(log_z=-np.inf, assignment=np.full(layout.num_variables, -1), **common)
    return InferenceResult(log_z=log_joint(problem, assignment), assignment=assignment, **common)


def _aligned(table: np.ndarray, scope: np.ndarray, clique: np.ndarray) -> np.ndarray:
    """``table`` (axes = ``scope``, distinct variables) as a view broadcastable over ``clique``'s axes."""
    axis_of = {int(u): j for j, u in enumerate(clique)}
    targets = [axis_of[int(u)] for u in scope]
    moved = np.transpose(table, np.argsort(targets))
    shape = [1] * clique.size
    for u in scope:
        shape[axis_of[int(u)]] = table.shape[list(scope).index(u)]
    return moved.reshape(shape)


def _upward(problem: Problem, tree: CliqueTree, reduce) -> tuple[list[np.ndarray], list[np.ndarray], float]:
    """Every clique's ``psi`` and upward message (scaled to largest entry 1), and the log of the scales.

    The log is ``-inf`` as soon as a message is all zero (the joint is zero everywhere)."""
    layout = problem.layout
    states = layout.num_states
    scopes = factor_scopes(layout)
    tables = [None] * layout.num_factors
    for group, batch in zip(layout.groups, problem.tables):
        for slot, f in enumerate(group.factors):
            tables[f] = batch[slot]
    log_scale = 0.0
    for f, table in enumerate(tables):
        scale = float(np.max(table, initial=0.0))
        if not scale > 0.0:
            return [], [], -np.inf
        tables[f] = table / scale
        log_scale += np.log(scale)
    living = [[] for _ in tree.cliques]
    for f, h in enumerate(tree.home):
        living[h].append(f)
    children = [[] for _ in tree.cliques]
    for i, p in enumerate(tree.parent):
        if p >= 0:
            children[p].append(i)
    psi, upward = [], []
    for i, clique in enumerate(tree.cliques):
        v = clique[0]
        shape = [1] * clique.size
        shape[0] = states[v]
        table = problem.evidence[layout.var_offset[v] : layout.var_offset[v + 1]].reshape(shape)
        table = np.broadcast_to(table, tuple(states[clique]))
        for f in living[i]:
            table = table * _aligned(tables[f], scopes[f], clique)
        for c in children[i]:
            table = table * _aligned(upward[c], tree.cliques[c][1:], clique)
        scale = float(np.max(table, initial=0.0))
        if not scale > 0.0:
            return psi, upward, -np.inf
        table = table / scale
        message = reduce(table, axis=0)
        message_scale = float(np.max(message, initial=0.0))
        log_scale += np.log(scale) + np.log(message_scale)
        psi.append(table)
        upward.append(message / message_scale)
    return psi, upward, log_scale


def _downward(tree: CliqueTree, psi: list[np.ndarray], upward: list[np.ndarray], reduce) -> list[np.ndarray]:
    """Every clique's belief, scaled to largest entry 1 (sum: the joint marginal; max: the max-marginal)."""
    beliefs: list[np.ndarray | None] = [None] * len(tree.cliques)
    for i in range(len(tree.cliques) - 1, -1, -1):
        belief = psi[i]
        p = tree.parent[i]
        if p >= 0:
            separator, parent = tree.cliques[i][1:], tree.cliques[p]
            shared = np.isin(parent, separator)
            kept = reduce(beliefs[p], axis=tuple(np.nonzero(~shared)[0]))
            down = _aligned(kept, parent[shared], separator)
            own = upward[i]
            down = np.divide(down, own, out=np.zeros(own.shape), where=own > 0)
            belief = belief * down.reshape((1, *down.shape))
        beliefs[i] = belief / np.max(belief)
    return beliefs


def _variable_beliefs(problem: Problem, tree: CliqueTree, cliques: list[np.ndarray], reduce) -> np.ndarray:
    """The flat belief vector: each variable's belief from its own clique (axis 0), normalised to sum 1."""
    layout = problem.layout
    beliefs = np.empty(layout.num_belief_entries)
    for v in range(layout.num_variables):
        table = cliques[tree.position[v]]
        belief = reduce(table, axis=tuple(range(1, table.ndim))) if table.ndim > 1 else table
        beliefs[layout.var_offset[v] : layout.var_offset[v + 1]] = belief / belief.sum()
    return beliefs


def _factor_beliefs(problem: Problem, tree: CliqueTree, cliques: list[np.ndarray], reduce) -> tuple[np.ndarray, ...]:
    """Per shape group ``(B, *shape)``: each factor's clique belief reduced onto its axes, normalised to sum 1."""
    out = []
    for group in problem.layout.groups:
        batch = np.empty((group.size, *group.shape))
        for slot, f in enumerate(group.factors):
            clique, table = tree.cliques[tree.home[f]], cliques[tree.home[f]]
            scope = group.variables[slot].tolist()
            others = tuple(j for j, u in enumerate(clique) if u not in scope)
            kept = reduce(table, axis=others) if others else table
            order = [u for u in clique.tolist() if u in scope]
            belief = np.transpose(kept, [order.index(u) for u in scope])
            batch[slot] = belief / belief.sum()
        out.append(batch)
    return tuple(out)


def _decode(tree: CliqueTree, psi: list[np.ndarray]) -> np.ndarray:
    """The MAP assignment ``(V,)``, decoded in reverse elimination order."""
    assignment = np.full(tree.order.size, -1, dtype=np.int64)
    for i in range(len(tree.cliques) - 1, -1, -1):
        clique = tree.cliques[i]
        column = psi[i][(slice(None), *assignment[clique[1:]])]
        assignment[clique[0]] = int(np.argmax(column))
    return assignment
