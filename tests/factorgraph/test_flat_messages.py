"""The compiled flat message loops (``factorgraph.messages``) against an explicit loop over every table entry.

One graph holds factors of arity 1 to 4 and many shapes, some axes in shuffled order and tables with
zeros, so every branch of the loops is visited. The reference multiplies each entry of a factor's
table by the messages of its other axes and accumulates it (sum or max) into the state of the kept
axis; 1e-12: the same products, summed in another order.
"""

import itertools
from pathlib import Path

import numpy as np
import pytest

from aifgraph.factorgraph import MAX, SUM, FactorGraph, io
from aifgraph.factorgraph.bp import _Messages
from aifgraph.factorgraph.messages import MESSAGE_FLOOR, factor_beliefs, factor_to_variable, run_sweeps
from aifgraph.factorgraph.schedule import bp_sweep
from aifgraph.factorgraph.support import positive_messages

ALARM = Path(__file__).parent / "data" / "libdai" / "alarm.fg"


def mixed_graph(seed=0):
    rng = np.random.default_rng(seed)
    graph = FactorGraph()
    variables = [graph.add_variable(f"v{i}", int(rng.integers(2, 5))) for i in range(7)]
    for arity in (1, 2, 2, 3, 3, 4, 1, 2, 4, 3):
        scope = [variables[i] for i in rng.choice(len(variables), arity, replace=False)]
        shape = tuple(v.num_states for v in scope)
        graph.add_factor(scope, rng.random(shape) * (rng.random(shape) > 0.25))
    return graph


def reference_message(layout, tables, incoming, edge, semiring):
    f, keep = layout.edge_factor[edge], layout.edge_axis[edge]
    group = layout.groups[layout.factor_group[f]]
    table = group.batch(tables)[layout.factor_slot[f]]
    edges = layout.edges_of(f)
    out = np.zeros(group.shape[keep])
    for index in itertools.product(*(range(d) for d in group.shape)):
        value = table[index]
        for axis, e in enumerate(edges):
            if axis != keep:
                value *= incoming[layout.edge_offset[e] + index[axis]]
        out[index[keep]] = out[index[keep]] + value if semiring is SUM else max(out[index[keep]], value)
    return out


@pytest.mark.parametrize("normalise", [True, False], ids=["normalised", "raw"])
@pytest.mark.parametrize("semiring", [SUM, MAX], ids=["sum", "max"])
def test_every_factor_to_variable_message_equals_an_explicit_loop(semiring, normalise):
    layout = mixed_graph().compile()
    rng = np.random.default_rng(1)
    tables = layout.load_tables()
    incoming = rng.random(layout.num_entries)
    out = np.full(layout.num_entries, np.nan)
    factor_to_variable(layout, tables, incoming, layout.all_edges, semiring, out, normalise=normalise)
    assert len({group.shape for group in layout.groups}) >= 8
    for e in range(layout.num_edges):
        expected = reference_message(layout, tables, incoming, e, semiring)
        if normalise and expected.sum() > 0:
            expected = expected / expected.sum()
        np.testing.assert_allclose(out[layout.edge_offset[e] : layout.edge_offset[e + 1]], expected, atol=1e-12)


def test_only_the_requested_edges_are_written():
    layout = mixed_graph().compile()
    out = np.full(layout.num_entries, -1.0)
    edges = np.array([0, 5], dtype=np.int64)
    factor_to_variable(layout, layout.load_tables(), np.ones(layout.num_entries), edges, SUM, out)
    written = np.zeros(layout.num_entries, dtype=bool)
    for e in edges:
        written[layout.edge_offset[e] : layout.edge_offset[e + 1]] = True
    assert np.all(out[~written] == -1.0) and np.all(out[written] >= 0.0)


def test_factor_beliefs_are_the_table_times_every_message_normalised():
    layout = mixed_graph(seed=3).compile()
    rng = np.random.default_rng(2)
    tables = layout.load_tables()
    incoming = rng.random(layout.num_entries)
    beliefs = layout.batches(factor_beliefs(layout, tables, incoming))
    for f in range(layout.num_factors):
        group = layout.groups[layout.factor_group[f]]
        expected = group.batch(tables)[layout.factor_slot[f]].copy()
        for axis, e in enumerate(layout.edges_of(f)):
            shape = [1] * group.arity
            shape[axis] = group.shape[axis]
            expected = expected * incoming[layout.edge_offset[e] : layout.edge_offset[e + 1]].reshape(shape)
        expected = expected / expected.sum() if expected.sum() > 0 else expected
        np.testing.assert_allclose(beliefs[layout.factor_group[f]][layout.factor_slot[f]], expected, atol=1e-12)


@pytest.mark.parametrize("schedule", ["parallel", "serial"])
def test_the_floor_leaves_a_run_that_does_not_underflow_unchanged(schedule):
    """On libDAI's alarm network (no message entry gets near the floor) the floored sweeps equal the
    unfloored ones bit for bit."""
    graph = io.read_fg(ALARM)
    problem = graph.infer("bp", max_iters=1).problem.scaled()
    layout = problem.layout
    floors = (np.zeros(layout.num_entries), MESSAGE_FLOOR * positive_messages(problem))
    runs = []
    for floor in floors:
        state = _Messages(problem)
        run_sweeps(layout, problem.table_data, problem.evidence, bp_sweep(layout, schedule), SUM, 0.0, 50, 0.0,
                   floor, state.to_variable, state.to_factor, state.beliefs)
        runs.append(state.to_variable)
    assert np.array_equal(runs[0], runs[1])
