"""Free energies of approximate posteriors on a factor graph (natural log, evidence included).

Evidence ``e_i`` enters as a unary factor on variable ``i``, so both energies include it.

- Bethe free energy of beliefs ``b_a`` (factors) and ``b_i`` (variables), ``d_i`` edges at ``i``::

      F = sum_a sum_{x_a} b_a ln(b_a / f_a) + sum_i (1 - d_i) sum_{x_i} b_i ln b_i - sum_i sum_{x_i} b_i ln e_i

  At a fixed point of sum-product belief propagation ``-F`` is the Bethe estimate of ``ln Z``;
  on a tree it is exactly ``ln Z``.
- Variational free energy of a fully factorised ``q = prod_i q_i``::

      F = -sum_a E_q[ln f_a] - sum_i E_{q_i}[ln e_i] - sum_i H[q_i] >= -ln Z

  with ``E_q[ln f_a]`` over a log table whose zeros were floored (see :mod:`factorgraph.meanfield`).

Convention ``0 ln 0 = 0``. Beliefs here are products of a table (or evidence) and messages, so a
positive belief never meets a zero table entry and every logarithm taken is finite.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernel import contract
from .layout import Problem


def _sum_x_log_y(x: np.ndarray, y: np.ndarray) -> float:
    """``sum x * ln y`` over the entries where ``x > 0``."""
    positive = x > 0
    return float(np.sum(x[positive] * np.log(y[positive])))


def bethe_free_energy(problem: Problem, beliefs: np.ndarray, factor_beliefs: np.ndarray) -> float:
    """The Bethe free energy of normalised beliefs.

    Args:
        problem: the graph, its tables and evidence.
        beliefs: flat belief vector, each variable's belief normalised.
        factor_beliefs: flat table vector (:mod:`factorgraph.layout`), each factor's belief
            normalised over its table.
    """
    layout = problem.layout
    return float(_bethe(factor_beliefs, problem.table_data, beliefs, problem.evidence, layout.var_offset,
                        layout.var_edge_ptr))


@njit(cache=True)
def _bethe(factor_beliefs, tables, beliefs, evidence, var_offset, var_edge_ptr):
    """The Bethe free energy in one pass over the flat vectors (the counting number of variable ``v``
    is ``1 - d_v``, its edges ``var_edge_ptr[v + 1] - var_edge_ptr[v]``)."""
    energy = 0.0
    for t in range(factor_beliefs.size):
        b = factor_beliefs[t]
        if b > 0.0:
            energy += b * (np.log(b) - np.log(tables[t]))
    for v in range(var_offset.size - 1):
        counting = 1.0 - (var_edge_ptr[v + 1] - var_edge_ptr[v])
        for i in range(var_offset[v], var_offset[v + 1]):
            b = beliefs[i]
            if b > 0.0:
                energy += b * (counting * np.log(b) - np.log(evidence[i]))
    return energy


def variational_free_energy(problem: Problem, log_tables: tuple[np.ndarray, ...], q: np.ndarray) -> float:
    """The variational free energy of ``q = prod_i q_i``.

    Args:
        problem: the graph and its evidence.
        log_tables: per shape group ``(B, *shape)``, the (floored) log tables.
        q: flat belief vector, each variable's ``q_i`` normalised.
    """
    layout = problem.layout
    q_on_edges = q[layout.entry_belief]
    expected_log = 0.0
    for group, log_table in zip(layout.groups, log_tables):
        marginals = [group.block(q_on_edges, axis) for axis in range(group.arity)]
        expected_log += float(np.sum(contract(log_table, marginals, None)))
    return -expected_log - _sum_x_log_y(q, problem.evidence) + _sum_x_log_y(q, q)
