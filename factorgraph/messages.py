"""The message updates of belief propagation, compiled over a :class:`~aifgraph.factorgraph.layout.FlatLayout`.

Messages live in flat vectors (layout module docstring), linear space, each message normalised to
sum 1 over its variable's states (an all-zero message, which says "impossible", stays all zero).
Tables live in one flat table vector; every shape goes through the same compiled loops, so a sweep
over a graph with dozens of table shapes is one call, not one call per shape.

- factor to variable: ``m_{a->i}(x_i) = (+)_{x_a \\ x_i} f_a(x_a) prod_{j != i} n_{j->a}(x_j)``, the
  semiring's elimination ``(+)`` (sum or max). With ``normalise=False`` and log tables it gives the
  expectations mean field needs, ``E_{q_{-i}}[ln f_a](x_i)`` (:func:`factor_to_variable`).
- variable to factor: ``n_{i->a}(x_i) = e_i(x_i) prod_{b != a} m_{b->i}(x_i)`` with ``e_i`` the
  evidence, and the belief ``b_i = e_i prod_b m_{b->i}`` normalised (:func:`variable_to_factor`). The
  product of "all messages but one" is taken with prefix and suffix products, never by dividing the
  full product by a message, so zero messages are exact and no NaN can appear. Running products are
  rescaled by a scalar when they get small; a scalar cancels when the message is normalised.
  Normalising divides by the total (never multiplies by its reciprocal, which overflows for a
  subnormal total).
- a **sweep** (:func:`run_sweeps`): the steps of a :class:`~aifgraph.factorgraph.schedule.Sweep`, each
  refreshing the variable-to-factor messages of some variables, recomputing some factor-to-variable
  messages from them, and accepting those with damping, ``m <- (1 - damping) m_new + damping m_old``,
  raised to a per-entry ``floor``. Sweeps repeat until no message changes by more than ``tol`` or
  ``max_iters`` sweeps ran, all inside one compiled call.

  The floor is what keeps BP's zeros sound in floating point. In exact arithmetic an entry is zero
  only when every configuration behind it meets a zero table or evidence entry or a zero message, so
  a zero is a proof of impossibility. In float64 a normalised message whose entries grow apart (a
  parallel schedule oscillating on deterministic tables drives ratios past ``1e308`` within a few
  hundred sweeps) rounds its small entries to 0, and those zeros then propagate into an all-zero
  belief that proves nothing. Loopy BP therefore passes :data:`MESSAGE_FLOOR` for every entry that
  zero propagation (:mod:`factorgraph.support`) leaves positive and 0 for the others; an entry
  above the floor is never changed, so runs that do not underflow are unaffected.
- zero propagation (:func:`propagate_support`): parallel max-product sweeps over indicator tables
  until the set of positive messages stops changing, in one compiled call (:mod:`factorgraph.support`).
- factor beliefs (:func:`factor_beliefs`): ``b_a(x_a) propto f_a(x_a) prod_j n_{j->a}(x_j)``.

Every function here takes the same array types (C-contiguous int64 and float64 vectors, a semiring
code), so numba keeps one compiled specialisation of each, cached on disk.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .layout import FlatLayout
from .semiring import Semiring

RESCALE_BELOW = 1e-150
"""A running product whose largest entry falls below this is divided by that entry (underflow guard)."""

MESSAGE_FLOOR = 1e-300
"""The least value a factor-to-variable message entry that may be positive takes in loopy BP (module docstring)."""


def factor_to_variable(
    layout: FlatLayout,
    tables: np.ndarray,
    incoming: np.ndarray,
    edges: np.ndarray,
    semiring: Semiring,
    out: np.ndarray,
    normalise: bool = True,
) -> None:
    """Write the factor-to-variable messages of ``edges`` into the flat message vector ``out``.

    Args:
        layout: the compiled graph.
        tables: flat table vector (:meth:`FlatLayout.load_tables`); linear space for belief
            propagation, log space for the mean-field expectations.
        incoming: flat message vector of the variable-to-factor messages ``n_{j->a}``.
        edges: int64 edge ids of the messages to compute.
        semiring: how the other axes are eliminated.
        out: flat message vector; only the entries of ``edges`` are written.
        normalise: normalise each message to sum 1 (belief propagation); False leaves the raw
            contraction (mean-field expectations over log tables).
    """
    _factor_to_variable(tables, incoming, edges, _structure(layout), semiring.code, normalise, out)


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
    _variable_to_factor(incoming, evidence, variables, _structure(layout), out, beliefs)


def run_sweeps(
    layout: FlatLayout,
    tables: np.ndarray,
    evidence: np.ndarray,
    sweep,
    semiring: Semiring,
    damping: float,
    max_iters: int,
    tol: float,
    floor: np.ndarray,
    to_variable: np.ndarray,
    to_factor: np.ndarray,
    beliefs: np.ndarray,
) -> tuple[float, int]:
    """Run sweeps of ``sweep`` (a :class:`~aifgraph.factorgraph.schedule.Sweep`) in place.

    Stops after ``max_iters`` sweeps or once a sweep changed no factor-to-variable message by more
    than ``tol``. ``floor`` is a flat message vector, the least value each accepted
    factor-to-variable entry takes (module docstring; zeros leave the messages as computed).
    ``to_variable`` holds the factor-to-variable messages (read and updated), ``to_factor`` and
    ``beliefs`` receive the last variable-side refresh of each variable.

    Returns:
        The largest message change of the last sweep and the number of sweeps run.
    """
    change, iterations = _run_sweeps(
        tables,
        evidence,
        sweep.refresh_ptr,
        sweep.refresh,
        sweep.edge_ptr,
        sweep.edges,
        _structure(layout),
        semiring.code,
        float(damping),
        int(max_iters),
        float(tol),
        floor,
        to_variable,
        to_factor,
        beliefs,
    )
    return float(change), int(iterations)


def propagate_support(
    layout: FlatLayout, tables: np.ndarray, evidence: np.ndarray, semiring: Semiring, to_variable: np.ndarray,
    to_factor: np.ndarray, beliefs: np.ndarray,
) -> None:
    """Parallel sweeps in place, from ``to_variable``, until a sweep changes which factor-to-variable
    entries are positive, or ``num_entries + 1`` sweeps: zero propagation
    (:mod:`factorgraph.support`) when ``tables`` and ``evidence`` are indicators. The loop ends with
    ``to_variable`` the messages whose support the next sweep keeps, and ``to_factor``, ``beliefs``
    refreshed from them."""
    _propagate_support(tables, evidence, layout.all_variables, layout.all_edges, _structure(layout), semiring.code,
                       to_variable, to_factor, beliefs)


def factor_beliefs(layout: FlatLayout, tables: np.ndarray, incoming: np.ndarray) -> np.ndarray:
    """Each factor's belief ``f_a prod_j n_{j->a}``, normalised over its table, as a flat table vector.

    ``incoming`` is the flat vector of the variable-to-factor messages; an all-zero belief stays zero."""
    out = np.empty_like(tables)
    _factor_beliefs(tables, incoming, _structure(layout), out)
    return out


def _structure(layout: FlatLayout) -> tuple:
    """The layout's index arrays the compiled loops read, in the order they take them."""
    return (
        layout.var_offset,
        layout.edge_offset,
        layout.var_edge_ptr,
        layout.var_edges,
        layout.edge_factor,
        layout.edge_axis,
        layout.factor_edge_ptr,
        layout.factor_edges,
        layout.factor_table_offset,
    )


@njit(cache=True)
def _variable_to_factor(incoming, evidence, variables, structure, out, beliefs):
    var_offset, edge_offset, var_edge_ptr, var_edges = structure[0], structure[1], structure[2], structure[3]
    max_states = 1
    for t in range(variables.size):
        max_states = max(max_states, var_offset[variables[t] + 1] - var_offset[variables[t]])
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
def _factor_messages(tables, incoming, edges, lo, hi, structure, code, normalise, out, scratch):
    """The messages of ``edges[lo:hi]`` into their entries of the flat message vector ``out``
    (``scratch``: :func:`_scratch`)."""
    edge_offset, edge_factor, edge_axis = structure[1], structure[4], structure[5]
    factor_edge_ptr, factor_edges, factor_table_offset = structure[6], structure[7], structure[8]
    index, offsets, dims = scratch[0], scratch[1], scratch[2]
    for t in range(lo, hi):
        e = edges[t]
        f = edge_factor[e]
        keep = edge_axis[e]
        first = factor_edge_ptr[f]
        k = factor_edge_ptr[f + 1] - first
        base = factor_table_offset[f]
        o = edge_offset[e]
        d = edge_offset[e + 1] - o
        if k == 1:
            for s in range(d):
                out[o + s] = tables[base + s]
        elif k == 2:
            other = factor_edges[first + 1 - keep]
            m = edge_offset[other]
            n = edge_offset[other + 1] - m
            if keep == 0:
                for i in range(d):
                    acc = 0.0
                    row = base + i * n
                    for j in range(n):
                        value = tables[row + j] * incoming[m + j]
                        acc = acc + value if code == 0 else max(acc, value)
                    out[o + i] = acc
            else:
                for s in range(d):
                    out[o + s] = 0.0
                for i in range(n):
                    weight = incoming[m + i]
                    row = base + i * d
                    for j in range(d):
                        value = tables[row + j] * weight
                        out[o + j] = out[o + j] + value if code == 0 else max(out[o + j], value)
        else:
            for s in range(d):
                out[o + s] = 0.0
            size = 1
            for j in range(k):
                edge = factor_edges[first + j]
                offsets[j] = edge_offset[edge]
                dims[j] = edge_offset[edge + 1] - edge_offset[edge]
                index[j] = 0
                size *= dims[j]
            for u in range(size):
                value = tables[base + u]
                if value != 0.0:
                    for j in range(k):
                        if j != keep:
                            value *= incoming[offsets[j] + index[j]]
                    s = o + index[keep]
                    out[s] = out[s] + value if code == 0 else max(out[s], value)
                j = k - 1
                index[j] += 1
                while index[j] == dims[j] and j > 0:
                    index[j] = 0
                    j -= 1
                    index[j] += 1
        if normalise:
            total = 0.0
            for s in range(d):
                total += out[o + s]
            if total > 0.0:
                for s in range(d):
                    out[o + s] /= total


@njit(cache=True)
def _scratch(structure):
    """Three int64 work vectors as long as the largest factor arity, for :func:`_factor_messages`."""
    factor_edge_ptr = structure[6]
    width = 1
    for f in range(factor_edge_ptr.size - 1):
        width = max(width, factor_edge_ptr[f + 1] - factor_edge_ptr[f])
    return np.zeros((3, width), dtype=np.int64)


@njit(cache=True)
def _factor_to_variable(tables, incoming, edges, structure, code, normalise, out):
    _factor_messages(tables, incoming, edges, 0, edges.size, structure, code, normalise, out, _scratch(structure))


@njit(cache=True)
def _run_sweeps(
    tables, evidence, refresh_ptr, refresh, edge_ptr, edges, structure, code, damping, max_iters, tol, floor,
    to_variable, to_factor, beliefs,
):
    edge_offset = structure[1]
    scratch = _scratch(structure)
    fresh = np.empty(to_variable.size)
    change = np.inf
    iterations = 0
    while iterations < max_iters and change > tol:
        change = 0.0
        for step in range(refresh_ptr.size - 1):
            _variable_to_factor(
                to_variable, evidence, refresh[refresh_ptr[step] : refresh_ptr[step + 1]], structure, to_factor, beliefs
            )
            _factor_messages(
                tables, to_factor, edges, edge_ptr[step], edge_ptr[step + 1], structure, code, True, fresh, scratch
            )
            for t in range(edge_ptr[step], edge_ptr[step + 1]):
                e = edges[t]
                for i in range(edge_offset[e], edge_offset[e + 1]):
                    value = max((1.0 - damping) * fresh[i] + damping * to_variable[i], floor[i])
                    change = max(change, abs(value - to_variable[i]))
                    to_variable[i] = value
        iterations += 1
    return change, iterations


@njit(cache=True)
def _propagate_support(tables, evidence, variables, edges, structure, code, to_variable, to_factor, beliefs):
    scratch = _scratch(structure)
    fresh = np.empty(to_variable.size)
    for _ in range(to_variable.size + 1):
        _variable_to_factor(to_variable, evidence, variables, structure, to_factor, beliefs)
        _factor_messages(tables, to_factor, edges, 0, edges.size, structure, code, True, fresh, scratch)
        same = True
        for i in range(fresh.size):
            if (fresh[i] > 0.0) != (to_variable[i] > 0.0):
                same = False
                break
        if same:
            return
        to_variable[:] = fresh


@njit(cache=True)
def _factor_beliefs(tables, incoming, structure, out):
    edge_offset, factor_edge_ptr, factor_edges, factor_table_offset = structure[1], structure[6], structure[7], structure[8]
    scratch = _scratch(structure)
    index, offsets, dims = scratch[0], scratch[1], scratch[2]
    for f in range(factor_table_offset.size):
        first = factor_edge_ptr[f]
        k = factor_edge_ptr[f + 1] - first
        base = factor_table_offset[f]
        size = 1
        for j in range(k):
            edge = factor_edges[first + j]
            offsets[j] = edge_offset[edge]
            dims[j] = edge_offset[edge + 1] - edge_offset[edge]
            index[j] = 0
            size *= dims[j]
        total = 0.0
        for t in range(size):
            value = tables[base + t]
            for j in range(k):
                value *= incoming[offsets[j] + index[j]]
            out[base + t] = value
            total += value
            j = k - 1
            index[j] += 1
            while index[j] == dims[j] and j > 0:
                index[j] = 0
                j -= 1
                index[j] += 1
        if total > 0.0:
            for t in range(size):
                out[base + t] /= total
