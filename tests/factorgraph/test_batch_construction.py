"""``FactorGraph.add_factors``: many factors of one shape at once, the same graph as one call each."""

import numpy as np
import pytest

from aifgraph.factorgraph import FactorGraph


def chain(n: int = 5) -> FactorGraph:
    graph = FactorGraph()
    for i in range(n):
        graph.add_variable(f"x{i}", 3 if i % 2 else 2)
    return graph


SCOPES = np.array([[0, 1], [2, 1], [2, 3], [4, 3]])


def test_a_batch_builds_the_graph_one_call_per_factor_builds():
    rng = np.random.default_rng(0)
    tables = rng.random((4, 2, 3))
    one_by_one, batched = chain(), chain()
    for scope, table in zip(SCOPES, tables):
        one_by_one.add_factor([one_by_one.variables[int(i)] for i in scope], table)
    batched.add_factors(SCOPES, tables)
    assert [f.name for f in batched.factors] == [f.name for f in one_by_one.factors]
    for a, b in zip(one_by_one.factors, batched.factors):
        assert [v.name for v in a.variables] == [v.name for v in b.variables]
        assert all(v is batched.variables[v.index] for v in b.variables)
        np.testing.assert_array_equal(a.table, b.table)
    np.testing.assert_allclose(batched.infer("exact").beliefs, one_by_one.infer("exact").beliefs, rtol=0, atol=0)


def test_scopes_may_be_names_and_a_single_table_is_copied_to_each_factor():
    graph = chain()
    table = np.arange(6.0).reshape(2, 3)
    first, second = graph.add_factors([("x0", "x1"), ("x2", "x1")], table, names=["a", "b"])
    first.table[0, 0] = 7.0
    assert second.table[0, 0] == 0.0 and table[0, 0] == 0.0
    assert graph.factor("b") is second and graph.factors_of("x1") == (first, second)


@pytest.mark.parametrize(
    "variables, tables, names, error, fragment",
    [
        (np.array([[0, 1], [1, 2]]), np.ones((2, 3)), None, ValueError, "factor 1 has shape (3, 2), factor 0 has (2, 3)"),
        (np.array([[0, 5]]), np.ones((2, 3)), None, ValueError, "indices must be in [0, 5)"),
        (SCOPES, np.ones((3, 2, 3)), None, ValueError, "tables has shape (3, 2, 3), expected (4, 2, 3) or (2, 3)"),
        (SCOPES, np.full((2, 3), np.nan), None, ValueError, "tables contains NaN"),
        (SCOPES, -np.ones((2, 3)), None, ValueError, "tables contains negative"),
        (SCOPES, np.ones((2, 3)), ["a", "a", "b", "c"], ValueError, "two factors of the batch share a name"),
        (SCOPES, np.ones((2, 3)), ["a", "b"], ValueError, "2 names for 4 factors"),
        ("x0", np.ones(2), None, TypeError, "variables must be a (B, k) integer array"),
    ],
)
def test_bad_input_is_refused_and_nothing_is_added(variables, tables, names, error, fragment):
    graph = chain()
    with pytest.raises(error) as raised:
        graph.add_factors(variables, tables, names=names)
    assert fragment in str(raised.value)
    assert graph.factors == ()


def test_a_name_already_in_the_graph_is_refused_before_anything_is_added():
    graph = chain()
    graph.add_factor(("x0",), np.ones(2), name="taken")
    with pytest.raises(ValueError, match="'taken' already exists"):
        graph.add_factors(SCOPES, np.ones((2, 3)), names=["a", "b", "taken", "c"])
    assert len(graph.factors) == 1


def test_default_names_that_collide_take_the_suffixes_one_call_each_would_give():
    one_by_one, batched = chain(), chain()
    for graph in (one_by_one, batched):
        graph.add_factor(("x0", "x1"), np.ones((2, 3)))
    batched.add_factors(np.array([[0, 1], [0, 1], [0, 1]]), np.ones((3, 2, 3)))
    for _ in range(3):
        one_by_one.add_factor(("x0", "x1"), np.ones((2, 3)))
    assert [f.name for f in batched.factors] == [f.name for f in one_by_one.factors]
    assert [f.name for f in batched.factors] == ["f(x0,x1)", "f(x0,x1)#1", "f(x0,x1)#2", "f(x0,x1)#3"]


def test_a_variable_twice_in_a_batched_scope_lists_the_factor_once_at_that_variable():
    graph = chain()
    pair, = graph.add_factors(np.array([[0, 0]]), np.array([[[1.0, 2.0], [3.0, 4.0]]]))
    assert graph.factors_of("x0") == (pair,)
    np.testing.assert_allclose(graph.infer("exact").marginal("x0"), [0.2, 0.8])
