"""Reading a MAP assignment out of max-product messages, and the value of an assignment.

- On a forest (:func:`backtrack`): each root takes the first state of largest max-marginal; then,
  factor by factor in breadth-first order, the factor's children take the first (row-major)
  maximiser of ``f_a(x_parent = chosen, x_children) prod_c n_{c->a}(x_c)``. Each
  ``n_{c->a}`` is the best value of the subtree below ``c``, so the assignment is a true argmax of
  the joint even when several states tie.
- On a graph with cycles (:func:`argmax_each`): each variable takes the first state of largest
  max-marginal. With ties this need not be a consistent argmax; max-product offers nothing better
  there.
"""

from __future__ import annotations

import numpy as np

from .kernel import contract
from .layout import FlatLayout, Problem
from .schedule import Forest
from .semiring import MAX


def backtrack(problem: Problem, tree: Forest, incoming: np.ndarray, beliefs: np.ndarray) -> np.ndarray:
    """The MAP assignment on a forest, shape ``(V,)``.

    Args:
        problem: the graph, its tables and evidence.
        tree: its rooted forest.
        incoming: flat message vector of the converged max-product variable-to-factor messages.
        beliefs: flat belief vector of the max-marginals.
    """
    layout = problem.layout
    assignment = np.full(layout.num_variables, -1, dtype=np.int64)
    for root in tree.roots:
        assignment[root] = np.argmax(beliefs[layout.var_offset[root] : layout.var_offset[root + 1]])
    for f in tree.factor_order:
        group = layout.groups[layout.factor_group[f]]
        slot = layout.factor_slot[f]
        parent_axis = tree.parent_axis[f]
        variables = group.variables[slot]
        messages = []
        for axis in range(group.arity):
            if axis == parent_axis:
                chosen = np.zeros((1, group.shape[axis]))
                chosen[0, assignment[variables[axis]]] = 1.0
                messages.append(chosen)
            else:
                messages.append(group.block(incoming, axis)[slot : slot + 1])
        table = problem.tables[layout.factor_group[f]][slot : slot + 1]
        scores = contract(table, messages, tuple(range(group.arity)), MAX)[0]
        best = np.unravel_index(np.argmax(scores), scores.shape)
        for axis in range(group.arity):
            if axis != parent_axis:
                assignment[variables[axis]] = best[axis]
    return assignment


def argmax_each(layout: FlatLayout, beliefs: np.ndarray) -> np.ndarray:
    """Each variable's first state of largest belief, shape ``(V,)``."""
    padded = np.full((layout.num_variables, layout.max_states), -1.0)
    within = np.arange(layout.num_belief_entries) - np.repeat(layout.var_offset[:-1], layout.num_states)
    padded[np.repeat(np.arange(layout.num_variables), layout.num_states), within] = beliefs
    return np.argmax(padded, axis=1)


def log_joint(problem: Problem, assignment: np.ndarray) -> float:
    """``ln`` of the unnormalised joint (every table and the evidence) at ``assignment``; ``-inf`` if 0."""
    layout = problem.layout
    values = [problem.evidence[layout.var_offset[:-1] + assignment]]
    for group, table in zip(layout.groups, problem.tables):
        index = (np.arange(group.size),) + tuple(assignment[group.variables[:, axis]] for axis in range(group.arity))
        values.append(table[index])
    with np.errstate(divide="ignore"):
        return float(sum(np.sum(np.log(v)) for v in values))
