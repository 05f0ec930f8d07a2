"""Zero propagation: a proof, when there is one, that no assignment has positive probability.

Belief propagation over the **support** of the model (each table and evidence vector replaced by
its indicator ``> 0``) marks a state impossible only when every configuration with it meets a zero:
its zeros are sound. Started from uniform messages, the set of zero message entries only grows, so
after at most ``num_entries`` sweeps it stops changing (arc consistency). If some variable is then
left no state, the joint is zero everywhere (``Z = 0``). The converse does not hold on graphs with
cycles: zero propagation can miss an impossibility that only exact inference finds.

Loopy belief propagation gets the same proof from its own messages, as long as they do not underflow:
it keeps every entry :func:`positive_messages` marks at least a floor (:mod:`factorgraph.messages`),
and an all-zero belief it still ends with is checked here before it is called a proof. Mean field,
which floors zero tables, uses :func:`support_is_possible` so that ``possible`` means the same in
every method.
"""

from __future__ import annotations

import numpy as np

from .layout import Problem
from .messages import propagate_support
from .semiring import MAX


def support_is_possible(problem: Problem) -> bool:
    """False when zero propagation leaves some variable of ``problem`` no possible state."""
    _, beliefs = _propagate_zeros(problem)
    return bool(np.all(np.maximum.reduceat(beliefs, problem.layout.var_offset[:-1]) > 0))


def positive_messages(problem: Problem) -> np.ndarray:
    """Boolean flat message vector: the factor-to-variable entries zero propagation leaves positive.

    Belief propagation (either semiring, any schedule, any damping) computes each of these entries
    positive in exact arithmetic, at every sweep: its zeros are a subset of zero propagation's."""
    to_variable, _ = _propagate_zeros(problem)
    return to_variable > 0


def _propagate_zeros(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Zero propagation to its fixed point: the factor-to-variable messages and the beliefs (indicators).

    It depends on the structure and on which table and evidence entries are positive only, so the
    layout keeps the last answer (``layout.derived["support"]``) with the support it was computed
    for, and a call on the same support (every call of a graph whose zeros stay put) reuses it."""
    layout = problem.layout
    tables, evidence = problem.table_data > 0, problem.evidence > 0
    cached = layout.derived.get("support")
    if cached is not None and np.array_equal(cached[0], tables) and np.array_equal(cached[1], evidence):
        return cached[2], cached[3]
    to_variable = layout.uniform_messages()
    to_factor = np.empty(layout.num_entries)
    beliefs = np.empty(layout.num_belief_entries)
    propagate_support(layout, tables.astype(np.float64), evidence.astype(np.float64), MAX, to_variable, to_factor,
                      beliefs)
    layout.derived["support"] = (tables, evidence, to_variable, beliefs)
    return to_variable, beliefs
