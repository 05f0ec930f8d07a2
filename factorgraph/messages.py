"""The two message updates of belief propagation on a :class:`~aifgraph.factorgraph.layout.FlatLayout`.

Messages live in flat vectors (layout module docstring), linear space, each message normalised to
sum 1 over its variable's states (an all-zero message, which says "impossible", stays all zero).

- :func:`factor_to_variable`: ``m_{a->i}(x_i) = (+)_{x_a \\ x_i} f_a(x_a) prod_{j != i} n_{j->a}(x_j)``,
  the semiring's elimination ``(+)`` (sum or max), computed block by block with
  :func:`~aifgraph.factorgraph.kernel.contract`. With ``normalise=False`` and log tables it gives the
  expectations mean field needs, ``E_{q_{-i}}[ln f_a](x_i)``.
- :func:`variable_to_factor`: ``n_{i->a}(x_i) = e_i(x_i) prod_{b != a} m_{b->i}(x_i)`` with ``e_i``
  the evidence, and the belief ``b_i = e_i prod_b m_{b->i}`` normalised. The product of "all
  messages but one" is taken with prefix and suffix products, never by dividing the full product
  by a message, so zero messages are exact and no NaN can appear. Running products are rescaled by
  a scalar when they get small; a scalar cancels when the message is normalised. Normalising
  divides by the total (never multiplies by its reciprocal, which overflows for a subnormal total).

Besides :func:`~aifgraph.factorgraph.kernel.contract`, the per-sweep work (the variable-side products, the
normalisation, the damped update :func:`accept_messages`) runs as compiled loops (numba, cached on
disk): one pass over the flat vectors each, instead of a dozen numpy passes over tiny rows.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernel import contract
from .layout import EdgeSet, FlatLayout
from .semiring import Semiring

RESCALE_BELOW = 1e-150
"""A running product whose largest entry falls below this is divided by that entry (underflow guard)."""


def normalise_messages(messages: np.ndarray) -> np.ndarray:
    """Each row of ``messages`` ``(n, d)`` normalised to sum 1, as a new array; all-zero rows stay zero."""
    return _normalised_rows(np.ascontiguousarray(messages, dtype=np.float64))


def accept_messages(current: np.ndarray, fresh: np.ndarray, entries: np.ndarray, damping: float) -> float:
    """Damped update of flat message vector ``current`` at ``entries``; returns the largest change.

    ``current[e] <- (1 - damping) * fresh[e] + damping * current[e]`` for each ``e`` in ``entries``.
    """
    return _accept(current, fresh, entries, float(damping))


def factor_to_variable(
    layout: FlatLayout,
    tables: tuple[np.ndarray, ...],
    incoming: np.ndarray,
    edges: EdgeSet,
    semiring: Semiring,
    out: np.ndarray,
    normalise: bool = True,
) -> None:
    """Write the factor-to-variable messages of ``edges`` into the flat vector ``out``.

    Args:
        layout: the compiled graph.
        tables: one batch ``(B, *shape)`` per shape group (:meth:`FlatLayout.load_tables`); linear
            space for belief propagation, log space for the mean-field expectations.
        incoming: flat message vector of the variable-to-factor messages ``n_{j->a}``.
        edges: which messages to compute.
        semiring: how the other axes are eliminated.
        out: flat message vector; only the entries of ``edges`` are written.
        normalise: normalise each message to sum 1 (belief propagation); False leaves the raw
            contraction (mean-field expectations over log tables).
    """
    for g, axis, slots in edges.blocks:
        group = layout.groups[g]
        table = tables[g] if slots is None else tables[g][slots]
        others = [
            None if j == axis else (group.block(incoming, j) if slots is None else group.block(incoming, j)[slots])
            for j in range(group.arity)
        ]
        message = contract(table, others, axis, semiring)
        if normalise:
            message = normalise_messages(message)
        if slots is None:
            group.block(out, axis)[...] = message
        else:
            group.block(out, axis)[slots] = message


def variable_to_factor(
    layout: FlatLayout,
    incoming: np.ndarray,
    evidence: np.ndarray,
    variables: np.ndarray,
    out: np.ndarray,
    beliefs: np.ndarray,
) -> None:
    """For each of ``variables``, write its outgoing messages into ``out`` and its belief into ``beliefs``.

    Args:
        layout: the compiled graph.
        incoming: flat message vector of the factor-to-variable messages ``m_{b->i}``.
        evidence: flat belief vector ``e``, non-negative (ones where nothing is observed).
        variables: int64 indices of the variables to update.
        out: flat message vector; the entries of every edge of ``variables`` are written, normalised.
        beliefs: flat belief vector; the entries of ``variables`` are written, normalised to sum 1
            (all zero when the evidence and the incoming messages leave no state possible).
    """
    _variable_to_factor(
        incoming,
        evidence,
        layout.var_offset,
        layout.edge_offset,
        layout.var_edge_ptr,
        layout.var_edges,
        variables,
        layout.max_states,
        out,
        beliefs,
    )


@njit(cache=True)
def _variable_to_factor(
    incoming, evidence, var_offset, edge_offset, var_edge_ptr, var_edges, variables, max_states, out, beliefs
):
    prefix = np.empty(max_states)
    suffix = np.empty(max_states)
    for t in range(variables.size):
        v = variables[t]
        low = var_offset[v]
        d = var_offset[v + 1] - low
        for s in range(d):
            prefix[s] = evidence[low + s]
            suffix[s] = 1.0
        for p in range(var_edge_ptr[v], var_edge_ptr[v + 1]):
            o = edge_offset[var_edges[p]]
            largest = 0.0
            for s in range(d):
                out[o + s] = prefix[s]
                prefix[s] *= incoming[o + s]
                largest = max(largest, prefix[s])
            if 0.0 < largest < RESCALE_BELOW:
                for s in range(d):
                    prefix[s] /= largest
        total = 0.0
        for s in range(d):
            total += prefix[s]
        divisor = total if total > 0.0 else np.inf
        for s in range(d):
            beliefs[low + s] = prefix[s] / divisor
        for p in range(var_edge_ptr[v + 1] - 1, var_edge_ptr[v] - 1, -1):
            o = edge_offset[var_edges[p]]
            total = 0.0
            largest = 0.0
            for s in range(d):
                out[o + s] *= suffix[s]
                total += out[o + s]
                suffix[s] *= incoming[o + s]
                largest = max(largest, suffix[s])
            if total > 0.0:
                for s in range(d):
                    out[o + s] /= total
            if 0.0 < largest < RESCALE_BELOW:
                for s in range(d):
                    suffix[s] /= largest


@njit(cache=True)
def _normalised_rows(messages):
    out = np.empty_like(messages)
    rows, d = messages.shape
    for r in range(rows):
        total = 0.0
        for s in range(d):
            total += messages[r, s]
        divisor = total if total > 0.0 else np.inf
        for s in range(d):
            out[r, s] = messages[r, s] / divisor
    return out


@njit(cache=True)
def _accept(current, fresh, entries, damping):
    change = 0.0
    for t in range(entries.size):
        e = entries[t]
        value = (1.0 - damping) * fresh[e] + damping * current[e]
        change = max(change, abs(value - current[e]))
        current[e] = value
    return change
