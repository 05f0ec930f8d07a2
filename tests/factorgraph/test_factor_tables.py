"""``Factor`` and ``ConditionalFactor``: validation, Dirichlet learning, growth fills."""

import numpy as np
import pytest

from aifgraph.factorgraph import ConditionalFactor, Factor, FactorGraph, Variable


@pytest.fixture
def variables():
    return Variable("s", 3, 0), Variable("o", 2, 1), Variable("a", 2, 2)


def test_factor_keeps_a_copy_of_its_table_in_linear_space(variables):
    s, o, _ = variables
    table = np.arange(6.0).reshape(3, 2)
    factor = Factor((s, o), table, name="f")
    table[0, 0] = 9.0
    np.testing.assert_array_equal(factor.table, np.arange(6.0).reshape(3, 2))
    assert factor.shape == (3, 2)


@pytest.mark.parametrize(
    "table, fragment",
    [(np.ones((2, 3)), r"expected \(3, 2\)"), (-np.ones((3, 2)), "negative"), (np.full((3, 2), np.nan), "NaN")],
)
def test_factor_constructor_refuses_bad_tables(variables, table, fragment):
    s, o, _ = variables
    with pytest.raises(ValueError, match=fragment):
        Factor((s, o), table)


def test_conditional_table_is_the_normalised_counts(variables):
    s, o, _ = variables
    counts = np.array([[1.0, 0.0, 3.0], [3.0, 0.0, 1.0]])
    factor = ConditionalFactor(o, (s,), counts=counts)
    np.testing.assert_allclose(factor.table, [[0.25, 0.0, 0.75], [0.75, 0.0, 0.25]])


def test_conditional_refuses_unnormalised_columns_unless_asked_to_normalise(variables):
    s, o, _ = variables
    with pytest.raises(ValueError, match="columns must sum to 1"):
        ConditionalFactor(o, (s,), np.ones((2, 3)))
    np.testing.assert_allclose(ConditionalFactor(o, (s,), np.ones((2, 3)), normalise=True).table, 0.5)


def test_learning_adds_lr_times_statistics_to_the_counts(variables):
    s, o, _ = variables
    factor = ConditionalFactor(o, (s,), counts=np.ones((2, 3)))
    statistics = np.array([[1.0, 0.0, 0.5], [0.0, 0.0, 0.5]])
    factor.learn(statistics, lr=2.0)
    np.testing.assert_allclose(factor.counts, [[3.0, 1.0, 2.0], [1.0, 1.0, 2.0]])
    np.testing.assert_allclose(factor.table, factor.counts / factor.counts.sum(axis=0))


def test_learn_outer_touches_only_the_columns_the_parent_belief_supports(variables):
    s, o, a = variables
    factor = ConditionalFactor(s, (s, a), counts=np.ones((3, 3, 2)))
    before = factor.counts.copy()
    factor.learn_outer(np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0]), lr=5.0)
    changed = np.argwhere(factor.counts != before)
    np.testing.assert_array_equal(changed, [[1, 0, 1]])
    assert factor.counts[1, 0, 1] == 6.0
    np.testing.assert_allclose(factor.table[:, 0, 1], [1 / 8, 6 / 8, 1 / 8])


def test_learning_without_counts_is_refused(variables):
    s, o, _ = variables
    factor = ConditionalFactor(o, (s,), np.full((2, 3), 0.5))
    with pytest.raises(ValueError, match="no Dirichlet counts"):
        factor.learn(np.ones((2, 3)))


def test_uniform_growth_of_a_parent_adds_uniform_columns(variables):
    s, o, _ = variables
    factor = ConditionalFactor(o, (s,), np.full((2, 3), 0.5))
    factor.grow(1, 2, fill="uniform")
    np.testing.assert_allclose(factor.table[:, 3:], 0.5)


def test_zero_growth_of_the_child_keeps_every_column_normalised(variables):
    s, o, _ = variables
    factor = ConditionalFactor(o, (s,), np.array([[0.2, 0.5, 1.0], [0.8, 0.5, 0.0]]))
    factor.grow(0, 1, fill="zero")
    np.testing.assert_allclose(factor.table.sum(axis=0), 1.0)
    np.testing.assert_array_equal(factor.table[2], 0.0)


def test_uniform_growth_of_a_plain_factor_is_a_neutral_potential(variables):
    s, o, _ = variables
    factor = Factor((s, o), np.full((3, 2), 2.0))
    factor.grow(0, 1, fill="uniform")
    np.testing.assert_array_equal(factor.table[3], 1.0)


@pytest.mark.parametrize("strided", ["grown with spare capacity", "diagonal of a repeated variable"])
def test_a_table_edited_in_place_between_two_infers_is_seen_when_its_storage_is_strided(strided):
    """The layout flattens each table view once where that is a view of the factor's storage; a grown
    table (a slice of a larger buffer) or a diagonal is not, and must be read again at every call."""
    graph = FactorGraph()
    y, x = graph.add_variable("y", 2), graph.add_variable("x", 2)
    if strided == "grown with spare capacity":
        factor = graph.add_factor((y, x), np.ones((2, 2)))
        graph.grow(x, 1, fill="uniform")
        table = factor.table.copy()
    else:
        factor = graph.add_factor((y, x, x), np.ones((2, 2, 2)))
        table = factor.table[:, [0, 1], [0, 1]]
    assert not graph.compile().table_views[0][0].flags.c_contiguous
    np.testing.assert_allclose(graph.infer("bp").marginal("y"), [0.5, 0.5])
    factor.table[0] *= 3.0
    expected = (3.0 * table[0].sum(), table[1].sum())
    np.testing.assert_allclose(graph.infer("bp").marginal("y"), np.array(expected) / sum(expected))
