"""Model and result files (:mod:`factorgraph.io`): round trips, the formats' conventions, malformed files."""

import runpy
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reference_graphs import random_table

from aifgraph.factorgraph import FactorGraph, io

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@st.composite
def numbered_graphs(draw):
    """Variables ``x0..x{n-1}`` (1-4 states), 1-6 factors of 1-3 distinct variables, tables with zeros."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    graph = FactorGraph()
    n = int(rng.integers(1, 6))
    variables = [graph.add_variable(f"x{i}", int(rng.integers(1, 5))) for i in range(n)]
    for i in range(n):
        graph.add_factor((variables[i],), random_table(rng, (variables[i].num_states,), 0.3))
    for _ in range(int(rng.integers(0, 6))):
        scope = [variables[i] for i in rng.choice(n, size=min(int(rng.integers(1, 4)), n), replace=False)]
        graph.add_factor(scope, random_table(rng, tuple(v.num_states for v in scope), 0.3))
    return graph


def same_graph(a: FactorGraph, b: FactorGraph) -> None:
    assert [(v.name, v.num_states) for v in a.variables] == [(v.name, v.num_states) for v in b.variables]
    assert [f.name for f in a.factors] == [f.name for f in b.factors]
    for f, g in zip(a.factors, b.factors):
        assert [v.name for v in f.variables] == [v.name for v in g.variables]
        np.testing.assert_array_equal(f.table, g.table)


@SETTINGS
@given(graph=numbered_graphs())
def test_uai_round_trip_gives_an_identical_graph(graph, tmp_path):
    io.write_uai(graph, tmp_path / "model.uai")
    same_graph(graph, io.read_uai(tmp_path / "model.uai"))


@SETTINGS
@given(graph=numbered_graphs())
def test_fg_round_trip_gives_an_identical_graph(graph, tmp_path):
    io.write_fg(graph, tmp_path / "model.fg")
    same_graph(graph, io.read_fg(tmp_path / "model.fg"))


def test_uai_tables_are_in_c_order_and_fg_tables_in_fortran_order(tmp_path):
    """The same factor f(x0, x1) = [[1, 2, 3], [4, 5, 6]] in both formats, by hand."""
    (tmp_path / "m.uai").write_text("MARKOV\n2\n2 3\n1\n2 0 1\n\n6\n1 2 3\n4 5 6\n")
    (tmp_path / "m.fg").write_text("1\n\n2\n0 1\n2 3\n6\n0 1\n1 4\n2 2\n3 5\n4 3\n5 6\n")
    expected = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    np.testing.assert_array_equal(io.read_uai(tmp_path / "m.uai").factors[0].table, expected)
    np.testing.assert_array_equal(io.read_fg(tmp_path / "m.fg").factors[0].table, expected)


def test_a_bayes_network_file_reads_as_its_factors_with_the_child_last(tmp_path):
    """P(x0) = [0.3, 0.7], P(x1 | x0) with rows x0: Z = 1 and P(x1 = 1) = 0.3 * 0.1 + 0.7 * 0.8 = 0.59."""
    (tmp_path / "bn.uai").write_text("BAYES\n2\n2 2\n2\n1 0\n2 0 1\n\n2\n0.3 0.7\n\n4\n0.9 0.1\n0.2 0.8\n")
    result = io.read_uai(tmp_path / "bn.uai").infer("exact")
    assert result.log_z == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(result.marginal("x1"), [0.41, 0.59], rtol=1e-14)


def test_fg_labels_survive_a_round_trip_and_unsorted_labels_keep_the_file_axis_order(tmp_path):
    """libDAI's documentation example: labels 4 8 7, cardinalities 3 2 2, index 4 (x4=1, x8=1, x7=0) = 8.4."""
    (tmp_path / "doc.fg").write_text("1\n\n3\n4 8 7\n3 2 2\n2\n4 8.4\n11 2.6\n")
    graph = io.read_fg(tmp_path / "doc.fg")
    assert [v.name for v in graph.variables] == ["x4", "x7", "x8"]
    assert [v.name for v in graph.factors[0].variables] == ["x4", "x8", "x7"]
    assert graph.factors[0].table[1, 1, 0] == 8.4 and graph.factors[0].table[2, 1, 1] == 2.6
    io.write_fg(graph, tmp_path / "again.fg")
    same_graph(graph, io.read_fg(tmp_path / "again.fg"))


def test_evidence_round_trip_and_the_older_form_with_a_sample_count(tmp_path):
    graph = FactorGraph()
    for i, states in enumerate((2, 3, 2)):
        graph.add_variable(f"x{i}", states)
    graph.observe("x1", 2)
    graph.observe("x2", 0)
    io.write_evidence(graph, tmp_path / "a.evid")
    assert io.read_evidence(tmp_path / "a.evid", graph) == {"x1": 2, "x2": 0}
    (tmp_path / "old.evid").write_text("1\n2 1 2 2 0\n")
    assert io.read_evidence(tmp_path / "old.evid", graph) == {"x1": 2, "x2": 0}


def test_results_round_trip_with_pr_in_base_ten(tmp_path):
    graph = FactorGraph()
    x, y = graph.add_variable("x0", 2), graph.add_variable("x1", 3)
    graph.add_factor((x, y), np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]))
    marginals = graph.infer("exact")
    io.write_marginals(marginals, tmp_path / "r.MAR")
    io.write_partition(marginals, tmp_path / "r.PR")
    io.write_map(graph.infer("exact", semiring="max"), tmp_path / "r.MAP")
    read = io.read_marginals(tmp_path / "r.MAR")
    np.testing.assert_array_equal(read[0], marginals.marginal(x))
    np.testing.assert_array_equal(read[1], marginals.marginal(y))
    assert float((tmp_path / "r.PR").read_text().split()[1]) == pytest.approx(np.log10(21.0), abs=1e-15)
    assert io.read_partition(tmp_path / "r.PR") == pytest.approx(np.log(21.0), abs=1e-14)
    np.testing.assert_array_equal(io.read_map(tmp_path / "r.MAP"), [1, 2])


MALFORMED = [
    ("m.uai", "MARKOF\n1\n2\n0\n", "line 1: expected the network type MARKOV or BAYES, got 'MARKOF'"),
    ("m.uai", "MARKOV\n2\n2 x\n0\n", "line 3: expected the cardinality of variable 1 (an integer), got 'x'"),
    ("m.uai", "MARKOV\n2\n2 2 2\n1\n2 0 1\n\n4\n1 1 1 1\n",
     "line 3: the line of cardinalities lists 3, but line 2 declares 2 variables"),
    ("m.uai", "MARKOV\n1\n2\n1\n1 3\n\n2\n1 1\n", "line 5: a variable index in the scope of factor 0 must be in [0, 1)"),
    ("m.uai", "MARKOV\n1\n2\n1\n1 0\n\n3\n1 1 1\n", "line 7: factor 0 over (2,) needs 2 entries, got 3"),
    ("m.uai", "MARKOV\n1\n2\n1\n1 0\n\n2\n1 -1\n", "line 8: entry 1 of factor 0 must be finite and non-negative"),
    ("m.uai", "MARKOV\n1\n2\n1\n1 0\n\n2\n1\n", "line 8: file ends where entry 1 of factor 0 was expected"),
    ("m.uai", "MARKOV\n1\n2\n1\n2 0 0\n", "line 5: factor 0 holds a variable twice"),
    ("m.uai", "MARKOV\n1\n2\n0\n7\n", "line 5: unexpected '7' after the end of the content"),
    ("m.fg", "1\n\n1\n0\n2\n1\n2 0.5\n", "line 7: a table index of factor 0 must be in [0, 2)"),
    ("m.fg", "2\n\n1\n0\n2\n0\n\n1\n0\n3\n0\n", "line 10: variable 0 has 3 states here but 2 at line 5"),
    ("m.fg", "# comment\n1\n\n1\n0\n2\n1\n0 abc\n", "line 8: expected the value at index 0 of factor 0 (a number)"),
    ("m.MAR", "MAP\n1 0\n", "line 1: expected the header MAR, got 'MAP'"),
]


@pytest.mark.parametrize("name, text, fragment", MALFORMED, ids=[case[2][:40] for case in MALFORMED])
def test_a_malformed_file_is_refused_naming_the_line(tmp_path, name, text, fragment):
    path = tmp_path / name
    path.write_text(text)
    reader = {".uai": io.read_uai, ".fg": io.read_fg, ".MAR": io.read_marginals}[path.suffix]
    with pytest.raises(ValueError) as raised:
        reader(path)
    assert f"{path} {fragment}" in str(raised.value)


def test_what_a_format_cannot_hold_is_refused_when_writing(tmp_path):
    graph = FactorGraph()
    x = graph.add_variable("x0", 2)
    graph.add_variable("x1", 2)
    graph.add_factor((x,), np.ones(2))
    with pytest.raises(ValueError, match=r"variables \['x1'\] are in no factor"):
        io.write_fg(graph, tmp_path / "g.fg")
    graph.observe(x, np.array([0.5, 1.0]))
    with pytest.raises(ValueError, match="evidence on x0 is soft"):
        io.write_evidence(graph, tmp_path / "g.evid")


def test_the_example_prints_a_map_file_that_reads_back(tmp_path, capsys):
    """examples/run_model_file.py on libDAI's maxprodbug.fg: the printed MAP is a true MAP (x1 = x2 != x3)."""
    root = Path(__file__).parents[2]
    example = runpy.run_path(str(root / "examples" / "run_model_file.py"))
    example["main"]([str(root / "tests/factorgraph/data/libdai/maxprodbug.fg"), "--task", "MAP"])
    (tmp_path / "out.MAP").write_text(capsys.readouterr().out)
    x1, x2, x3 = io.read_map(tmp_path / "out.MAP")
    assert x1 == x2 != x3
