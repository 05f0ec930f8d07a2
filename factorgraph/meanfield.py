"""Mean-field variational inference: coordinate ascent on a fully factorised ``q = prod_i q_i``.

The fixed-point equation of each variable, evidence ``e_i`` included::

    q_i(x_i)  propto  e_i(x_i) exp( sum_{a ni i} E_{q_{-i}}[ln f_a](x_i) )

``E_{q_{-i}}[ln f_a]`` is a contraction of the log table with the other variables' ``q``
(:func:`~aifgraph.factorgraph.messages.factor_to_variable` with ``normalise=False``). A zero table entry has
no finite log: it is floored at ``ln(log_floor)`` (:class:`MeanFieldConfig`), so a state that a
zero forbids is pushed to (nearly) zero mass and nothing is ever NaN. Zero evidence is exact
(``q_i = 0`` there).

A sweep updates the variables one colour class at a time (:mod:`aifgraph.factorgraph.schedule`), which is
coordinate ascent: the free energy never increases. ``q`` starts at the normalised evidence
(uniform where nothing is observed). The result's ``free_energy`` is the variational free energy
and ``log_z = -free_energy``, a lower bound on ``ln Z`` (with strictly positive tables; with zeros
the floor makes it a finite surrogate). ``possible`` comes from zero propagation
(:mod:`aifgraph.factorgraph.support`), as in belief propagation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .free_energy import variational_free_energy
from .kernel import contract
from .layout import Problem
from .messages import factor_to_variable
from .result import InferenceResult
from .schedule import meanfield_sweep
from .semiring import SUM
from .support import support_is_possible


@dataclass(frozen=True)
class MeanFieldConfig:
    """Options of mean field (``infer("meanfield")``).

    Attributes:
        max_iters: most sweeps to run, >= 1.
        tol: stop when no ``q_i(x)`` changes by more than this in a sweep, >= 0.
        log_floor: zero table entries count as this in ``ln f``; ``1e-300`` (``ln`` about -690.8) is far
            below any probability a model states on purpose, yet finite.
    """

    max_iters: int = 100
    tol: float = 1e-9
    log_floor: float = 1e-300

    def __post_init__(self):
        if isinstance(self.max_iters, bool) or not isinstance(self.max_iters, (int, np.integer)) or self.max_iters < 1:
            raise ValueError(f"max_iters must be an integer >= 1, got {self.max_iters!r}")
        if not isinstance(self.tol, (int, float)) or not 0.0 <= self.tol < np.inf:
            raise ValueError(f"tol must be a finite number >= 0, got {self.tol!r}")
        if not isinstance(self.log_floor, (int, float)) or not 0.0 < self.log_floor < 1.0:
            raise ValueError(f"log_floor must be a number in (0, 1), got {self.log_floor!r}")


def run_meanfield(problem: Problem, config: MeanFieldConfig) -> InferenceResult:
    """Mean field by coordinate ascent; stops after ``max_iters`` sweeps or when converged."""
    layout = problem.layout
    log_tables = np.log(np.maximum(problem.table_data, config.log_floor))
    with np.errstate(divide="ignore"):
        log_evidence = np.log(problem.evidence)
    start = problem.scaled().evidence
    q = start / np.repeat(np.add.reduceat(start, layout.var_offset[:-1]), layout.num_states)
    q_on_edges = np.empty(layout.num_entries)
    expected_log = np.zeros(layout.num_entries)
    steps = meanfield_sweep(layout)
    change, iterations = np.inf, 0
    while iterations < config.max_iters and change > config.tol:
        change = 0.0
        for step in steps:
            np.take(q, layout.entry_belief, out=q_on_edges)
            factor_to_variable(layout, log_tables, q_on_edges, step.edges, SUM, expected_log, normalise=False)
            change = max(
                change,
                _update_q(
                    expected_log,
                    log_evidence,
                    layout.var_offset,
                    layout.edge_offset,
                    layout.var_edge_ptr,
                    layout.var_edges,
                    step.variables,
                    layout.max_states,
                    q,
                ),
            )
        iterations += 1
    np.take(q, layout.entry_belief, out=q_on_edges)
    factor_beliefs = []
    for group, table in zip(layout.groups, problem.tables):
        marginals = [group.block(q_on_edges, axis) for axis in range(group.arity)]
        factor_beliefs.append(contract(np.ones_like(table), marginals, tuple(range(group.arity))))
    energy = variational_free_energy(problem, layout.batches(log_tables), q)
    return InferenceResult(
        method="meanfield",
        semiring=SUM,
        problem=problem,
        beliefs=q,
        factor_beliefs=tuple(factor_beliefs),
        log_z=-energy,
        converged=change <= config.tol,
        iterations=iterations,
        max_change=float(change),
        free_energy=energy,
        possible=support_is_possible(problem),
    )


@njit(cache=True)
def _update_q(expected_log, log_evidence, var_offset, edge_offset, var_edge_ptr, var_edges, variables, max_states, q):
    """Set each ``q_i`` of ``variables`` from its fixed-point equation; return the largest change."""
    logits = np.empty(max_states)
    change = 0.0
    for t in range(variables.size):
        v = variables[t]
        low = var_offset[v]
        d = var_offset[v + 1] - low
        for s in range(d):
            logits[s] = log_evidence[low + s]
        for p in range(var_edge_ptr[v], var_edge_ptr[v + 1]):
            o = edge_offset[var_edges[p]]
            for s in range(d):
                logits[s] += expected_log[o + s]
        top = -np.inf
        for s in range(d):
            top = max(top, logits[s])
        total = 0.0
        for s in range(d):
            logits[s] = np.exp(logits[s] - top)
            total += logits[s]
        for s in range(d):
            value = logits[s] / total
            change = max(change, abs(value - q[low + s]))
            q[low + s] = value
    return change
