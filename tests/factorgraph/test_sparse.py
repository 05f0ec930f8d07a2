"""SparseConditionalFactor: the dense ConditionalFactor's learning semantics in column slots."""

import numpy as np
import pytest

from aifgraph.factorgraph.factor import ConditionalFactor
from aifgraph.factorgraph.graph import FactorGraph
from aifgraph.factorgraph.sparse import EMPTY, SparseConditionalFactor
from aifgraph.factorgraph.variable import Variable


def transition_pair(n=4, actions=3):
    state = Variable("s", n, 0)
    action = Variable("a", actions, 1)
    sparse = SparseConditionalFactor(state, [state, action], capacity=1, name="B")
    dense = ConditionalFactor(state, [state, action], counts=np.zeros((n, n, actions)), name="B")
    return sparse, dense


def test_learning_entries_matches_the_dense_factor_learning_the_same_statistics():
    rng = np.random.default_rng(0)
    sparse, dense = transition_pair()
    for _ in range(20):
        child, prev, a = rng.integers(4), rng.integers(4), rng.integers(3)
        value, lr = rng.random(), rng.uniform(0.5, 10)
        sparse.learn_entries(child, [prev, a], value, lr=lr)
        stats = np.zeros((4, 4, 3))
        stats[child, prev, a] = value
        dense.learn(stats, lr=lr)
    np.testing.assert_allclose(sparse.dense(), dense.table, rtol=0, atol=1e-15)


def test_learn_outer_matches_the_dense_learn_outer():
    sparse, dense = transition_pair()
    q_next = np.array([0.0, 0.3, 0.7, 0.0])
    q_prev = np.array([0.5, 0.0, 0.0, 0.5])
    action = np.array([0.0, 1.0, 0.0])
    sparse.learn_outer(q_next, q_prev, action, lr=2.0)
    dense.learn_outer(q_next, q_prev, action, lr=2.0)
    np.testing.assert_allclose(sparse.dense(), dense.table, atol=1e-15)


def test_duplicate_entries_in_one_call_add_up_in_one_slot():
    sparse, _ = transition_pair()
    sparse.learn_entries([2, 2], [[0, 0], [1, 1]], [1.0, 3.0])
    rows, probs = sparse.column(0, 1)
    assert rows.tolist() == [2] and probs.tolist() == [1.0]
    assert sparse.counts[0, 1, 0] == 4.0


def test_capacity_doubles_when_a_column_needs_more_slots():
    sparse, _ = transition_pair()
    assert sparse.capacity == 1
    sparse.learn_entries([0, 1, 2], [[3, 3, 3], [0, 0, 0]], 1.0)
    assert sparse.capacity >= 3
    np.testing.assert_allclose(sparse.dense()[:, 3, 0], [1 / 3, 1 / 3, 1 / 3, 0])


def test_untouched_columns_stay_all_zero_as_in_the_dense_factor():
    sparse, _ = transition_pair()
    sparse.learn_entries(1, [0, 0], 1.0)
    table = sparse.dense()
    assert table[:, 0, 0].sum() == 1.0
    assert table.sum() == 1.0


def test_predict_equals_the_dense_contraction():
    rng = np.random.default_rng(1)
    sparse, _ = transition_pair()
    sparse.learn_entries(rng.integers(4, size=30), [rng.integers(4, size=30), rng.integers(3, size=30)],
                         rng.random(30))
    belief = rng.dirichlet(np.ones(4))
    for a in range(3):
        np.testing.assert_allclose(sparse.predict(belief, a), sparse.dense()[:, :, a] @ belief, atol=1e-15)


def test_likelihood_is_the_dense_row():
    rng = np.random.default_rng(2)
    sparse, _ = transition_pair()
    sparse.learn_entries(rng.integers(4, size=30), [rng.integers(4, size=30), rng.integers(3, size=30)],
                         rng.random(30))
    for child in range(4):
        np.testing.assert_allclose(sparse.likelihood(child), sparse.dense()[child], atol=1e-15)


def test_dense_block_restricts_rows_and_columns():
    sparse, _ = transition_pair()
    sparse.learn_entries([1, 2], [[0, 0], [2, 2]], [1.0, 3.0])
    block = sparse.dense_block(np.array([2, 1]), np.array([0]), np.array([2]))
    np.testing.assert_allclose(block[:, 0, 0], [0.75, 0.25])


def test_growth_adds_empty_columns_and_keeps_old_entries():
    sparse, _ = transition_pair()
    sparse.learn_entries(1, [0, 0], 1.0)
    before = sparse.dense()
    for axis in (0, 1):
        sparse.grow(axis, 2)
    sparse.variables[0].num_states += 2
    after = sparse.dense()
    assert after.shape == (6, 6, 3)
    np.testing.assert_array_equal(after[:4, :4], before)
    assert after[4:].sum() == 0 and after[:, 4:].sum() == 0
    assert (sparse.rows[4:] == EMPTY).all()


def test_growth_with_a_non_zero_fill_is_refused():
    sparse, _ = transition_pair()
    with pytest.raises(ValueError, match="fill must be 'zero'"):
        sparse.grow(1, 1, fill="uniform")


def test_memory_is_linear_in_the_number_of_columns():
    small, _ = transition_pair(n=100)
    large, _ = transition_pair(n=1000)
    assert large.nbytes == pytest.approx(10 * small.nbytes, rel=0.01)


@pytest.mark.parametrize(
    "child, parents, values, match",
    [
        (4, [0, 0], 1.0, "axis 0"),
        (0, [0, 3], 1.0, "axis 2"),
        (0, [0, 0], -1.0, "non-negative"),
        (0, [0, 0], np.nan, "non-negative"),
        (0.5, [0, 0], 1.0, "integers"),
    ],
)
def test_bad_entries_are_refused_naming_the_problem(child, parents, values, match):
    sparse, _ = transition_pair()
    with pytest.raises((ValueError, TypeError), match=match):
        sparse.learn_entries(child, parents, values)


def test_a_factor_rebuilt_from_its_slots_is_the_same_factor():
    rng = np.random.default_rng(3)
    sparse, _ = transition_pair()
    sparse.learn_entries(rng.integers(4, size=30), [rng.integers(4, size=30), rng.integers(3, size=30)],
                         rng.random(30))
    rebuilt = SparseConditionalFactor.from_slots(sparse.child, sparse.parents, sparse.rows, sparse.counts, name="B")
    for name in ("rows", "counts", "probs"):
        assert np.array_equal(getattr(rebuilt, name), getattr(sparse, name)), name
    rebuilt.learn_entries(1, [2, 0], 1.0)
    sparse.learn_entries(1, [2, 0], 1.0)
    np.testing.assert_array_equal(rebuilt.dense(), sparse.dense())


@pytest.mark.parametrize("rows, counts, match", [
    (np.full((4, 3, 2), EMPTY), np.zeros((4, 3, 1)), "shape"),
    (np.full((4, 2, 2), EMPTY), np.zeros((4, 2, 2)), "shape"),
    (np.full((4, 3, 2), 4), np.ones((4, 3, 2)), "rows must be in"),
    (np.stack([np.full((4, 3), EMPTY), np.zeros((4, 3), dtype=int)], axis=-1), np.zeros((4, 3, 2)), "come first"),
    (np.zeros((4, 3, 2), dtype=int), np.ones((4, 3, 2)), "same child state"),
    (np.full((4, 3, 1), EMPTY), np.ones((4, 3, 1)), "count 0"),
    (np.zeros((4, 3, 1), dtype=int), -np.ones((4, 3, 1)), "non-negative"),
])
def test_slots_that_no_learning_could_leave_are_refused(rows, counts, match):
    sparse, _ = transition_pair()
    with pytest.raises(ValueError, match=match):
        SparseConditionalFactor.from_slots(sparse.child, sparse.parents, rows, counts, name="B")


def test_a_sparse_factor_added_to_a_graph_grows_with_its_variables_and_blocks_message_passing():
    from aifgraph.factorgraph import FactorGraph

    graph = FactorGraph()
    s = graph.add_variable("s", 2)
    a = graph.add_variable("a", 3)
    factor = graph.add(SparseConditionalFactor(s, [s, a], name="B"))
    graph.grow(s, 2)
    assert factor.shape == (4, 4, 3)
    with pytest.raises(ValueError, match="sparse factors"):
        graph.infer("exact")


def test_adding_a_factor_over_another_graphs_variable_is_refused():
    from aifgraph.factorgraph import FactorGraph

    mine, other = FactorGraph(), FactorGraph()
    mine.add_variable("s", 2)
    stranger = other.add_variable("t", 2)
    with pytest.raises(ValueError, match="not a variable of this graph"):
        mine.add(SparseConditionalFactor(stranger, [stranger], name="B"))


def test_scale_column_keeps_probabilities_and_weakens_the_evidence():
    child, parent = Variable("s", 3, 0), Variable("a", 2, 1)
    factor = SparseConditionalFactor(child, [parent])
    factor.learn_entries([0, 1], [[1, 1]], [9.0, 1.0])
    probs = factor.column(1)[1].copy()
    factor.scale_column([1], 0.1)
    assert np.allclose(factor.column(1)[1], probs)
    factor.learn_entries(2, [1], 1.0)  # one count now weighs as much as the whole scaled column
    rows, p = factor.column(1)
    assert dict(zip(rows.tolist(), p.tolist()))[2] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="factor"):
        factor.scale_column([1], 0.0)


def test_changed_columns_are_the_columns_learnt_since_the_last_call():
    rng = np.random.default_rng(3)
    sparse, _ = transition_pair(n=5)
    sparse.watch_columns()
    for _ in range(6):
        before = sparse.probs.copy()
        learnt = []
        for _ in range(2):
            prev, a = rng.integers(5, size=4), rng.integers(3, size=4)
            sparse.learn_entries(rng.integers(5, size=4), [prev, a], rng.random(4) + 0.1)
            learnt.extend((prev * 3 + a).tolist())
        sparse.scale_column([int(rng.integers(5)), int(rng.integers(3))], 0.5)  # keeps the probabilities
        changed = sparse.changed_columns()
        assert changed.tolist() == sorted(set(learnt))
        width = min(before.shape[-1], sparse.capacity)
        differs = (sparse.probs[..., :width] != before[..., :width]).any(axis=-1) \
            | (sparse.probs[..., width:] != 0).any(axis=-1)
        assert set(np.flatnonzero(differs.ravel()).tolist()) <= set(changed.tolist())
    assert sparse.changed_columns().size == 0  # the record is cleared by each call


def test_changed_columns_needs_watch_columns_first():
    sparse, _ = transition_pair()
    with pytest.raises(ValueError, match="watch_columns"):
        sparse.changed_columns()


def test_likelihood_of_the_counts_is_the_dense_row_of_the_counts():
    rng = np.random.default_rng(4)
    sparse, dense = transition_pair()
    child, prev, a = rng.integers(4, size=30), rng.integers(4, size=30), rng.integers(3, size=30)
    values = rng.random(30)
    sparse.learn_entries(child, [prev, a], values)
    counts = np.zeros((4, 4, 3))
    np.add.at(counts, (child, prev, a), values)
    for state in range(4):
        np.testing.assert_allclose(sparse.likelihood(state, counts=True), counts[state], atol=1e-14)


def test_learn_outer_from_non_zero_entries_is_learn_outer_from_the_dense_beliefs():
    from_dense, _ = transition_pair()
    from_pairs, _ = transition_pair()
    q_next = np.array([0.0, 0.3, 0.7, 0.0])
    q_prev = np.array([0.5, 0.0, 0.0, 0.5])
    action = np.array([0.0, 1.0, 0.0])
    from_dense.learn_outer(q_next, q_prev, action, lr=2.0)
    from_pairs.learn_outer((np.array([1, 2, 3]), np.array([0.3, 0.7, 0.0])), (np.array([0, 3]), np.array([0.5, 0.5])),
                           action, lr=2.0)
    np.testing.assert_array_equal(from_pairs.rows, from_dense.rows)
    np.testing.assert_array_equal(from_pairs.counts, from_dense.counts)


@pytest.mark.parametrize("pair, match", [((np.array([0, 4]), np.array([1.0, 1.0])), r"\[0, 4\)"),
                                         ((np.array([0, 1]), np.array([1.0])), "one length"),
                                         ((np.array([0]), np.array([-1.0])), "non-negative")])
def test_bad_non_zero_entries_are_refused(pair, match):
    sparse, _ = transition_pair()
    with pytest.raises(ValueError, match=match):
        sparse.learn_outer(pair, np.array([1.0, 0, 0, 0]), np.array([1.0, 0, 0]))


def test_entries_learnt_after_a_second_parent_grows_are_kept():
    """Learning writes through a (columns, slots) view of the tables: after the second parent (here an
    action axis) grows, the entries learnt on its new state are in the table, as a dense table says."""
    g = FactorGraph()
    s = g.add_variable("s", 3)
    a = g.add_variable("a", 2)
    f = g.add(SparseConditionalFactor(s, [s, a], capacity=2, name="B"))
    g.grow(a, 1)
    f.learn_entries([1], [[2], [2]], 1.0)
    f.learn_entries([0], [[0], [1]], 2.0)
    g.grow(a, 2)
    f.learn_entries([2], [[1], [4]], 3.0)
    dense = f.dense()
    assert dense[1, 2, 2] == 1.0 and dense[0, 0, 1] == 1.0 and dense[2, 1, 4] == 1.0
    assert dense.sum() == 3.0
