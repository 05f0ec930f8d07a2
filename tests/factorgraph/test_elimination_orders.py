"""Elimination orders (:mod:`factorgraph.elimination`): the greedy heuristics, the order search and its prediction.

The greedy runs keep their scores up to date edge by edge; they are checked against a reference that
recomputes every score from the remaining graph at every step (slow and obviously right). Generated
graphs are grids and random graphs with state counts 2 to 6, built with uniform tables (only the
structure matters to an order).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from reference_graphs import joint, loopy_graphs, marginal

from aifgraph.factorgraph import EliminationConfig, FactorGraph, io
from aifgraph.factorgraph.elimination import HEURISTICS, fitting_clique_tree, greedy_order, interaction_graph

DATA = Path(__file__).parent / "data" / "uai2014"
PLAIN_MIN_FILL = EliminationConfig(heuristics=("min_fill",), restarts=0)


def grid(rows: int, cols: int, rng: np.random.Generator) -> FactorGraph:
    graph = FactorGraph()
    cells = [[graph.add_variable(f"g{r}_{c}", int(rng.integers(2, 7))) for c in range(cols)] for r in range(rows)]
    for r in range(rows):
        for c in range(cols):
            for dr, dc in ((0, 1), (1, 0)):
                if r + dr < rows and c + dc < cols:
                    a, b = cells[r][c], cells[r + dr][c + dc]
                    graph.add_factor((a, b), np.ones((a.num_states, b.num_states)))
    return graph


def random_graph(size: int, density: float, rng: np.random.Generator) -> FactorGraph:
    graph = FactorGraph()
    nodes = [graph.add_variable(f"x{i}", int(rng.integers(2, 7))) for i in range(size)]
    for i in range(size):
        graph.add_factor((nodes[i],), np.ones(nodes[i].num_states))
        for j in range(i + 1, size):
            if rng.random() < density:
                graph.add_factor((nodes[i], nodes[j]), np.ones((nodes[i].num_states, nodes[j].num_states)))
    return graph


def generated_graphs():
    rng = np.random.default_rng(22)
    graphs = [grid(rows, cols, rng) for rows, cols in ((3, 3), (4, 4), (4, 6), (5, 5), (6, 6), (3, 9))]
    graphs += [random_graph(int(rng.integers(8, 26)), float(rng.uniform(0.1, 0.4)), rng) for _ in range(24)]
    return graphs


GRAPHS = generated_graphs()


def reference_order(adjacency, states, heuristic):
    """Greedy elimination recomputing every score from scratch: (score..., index) least first."""
    adjacency = [set(a) for a in adjacency]
    remaining = set(range(len(states)))
    order, entries = [], []

    def score(v):
        near = sorted(adjacency[v])
        missing = [(a, b) for i, a in enumerate(near) for b in near[i + 1:] if b not in adjacency[a]]
        fill, weighted = len(missing), sum(states[a] * states[b] for a, b in missing)
        weight = states[v] * math.prod(states[u] for u in near)
        return {
            "min_fill": (fill, weight),
            "weighted_min_fill": (weighted, weight),
            "min_weight": (weight, fill),
            "min_degree": (len(near), weight),
        }[heuristic] + (v,)

    while remaining:
        v = min(remaining, key=score)
        entries.append(states[v] * math.prod(states[u] for u in adjacency[v]))
        for a in adjacency[v]:
            adjacency[a] |= adjacency[v] - {a}
            adjacency[a].discard(v)
        remaining.discard(v)
        adjacency[v] = set()
        order.append(v)
    return order, entries


@pytest.mark.parametrize("heuristic", HEURISTICS)
def test_incremental_scores_give_the_order_of_scores_recomputed_at_every_step(heuristic):
    for graph in GRAPHS:
        layout = graph.compile()
        adjacency, states = interaction_graph(layout), [int(s) for s in layout.num_states]
        run = greedy_order(adjacency, states, heuristic)
        assert (run.order, run.entries) == reference_order(adjacency, states, heuristic)


def test_the_search_is_never_worse_than_plain_min_fill_in_largest_clique_entries():
    improved = 0
    for graph in GRAPHS:
        layout = graph.compile()
        adjacency, states = interaction_graph(layout), [int(s) for s in layout.num_states]
        _, plain = reference_order(adjacency, states, "min_fill")
        found = graph.clique_tree()
        assert found.largest_clique_entries <= max(plain)
        improved += found.largest_clique_entries < max(plain)
    assert improved > 0, "the generated graphs should include some where the search finds a smaller clique"


def test_weighted_min_fill_beats_min_fill_when_the_fill_edge_joins_large_variables():
    """Hand-worked: the cycle a - c - b - d - a, ``a`` binary, ``b``, ``c``, ``d`` with 10 states.
    Every variable has one fill edge. Min-fill breaks the tie by weight (a, c, d: 200 entries; b: 1000)
    and index: it eliminates ``a``, joining ``c``-``d`` (10 x 10), and is left with the triangle b, c, d:
    a 1000-entry clique. Weighted min-fill counts ``a``'s fill edge as 100 and ``c``'s (``a``-``b``) as
    20: it eliminates ``c`` and is left with the triangle a, b, d: 200 entries."""
    graph = FactorGraph()
    a, b, c, d = (graph.add_variable(name, k) for name, k in (("a", 2), ("b", 10), ("c", 10), ("d", 10)))
    for u, v in ((a, c), (c, b), (b, d), (d, a)):
        graph.add_factor((u, v), np.ones((u.num_states, v.num_states)))
    plain = graph.clique_tree(PLAIN_MIN_FILL)
    weighted = graph.clique_tree(EliminationConfig(heuristics=("weighted_min_fill",), restarts=0))
    assert plain.order[0] == a.index and plain.largest_clique_entries == 1000
    assert weighted.order[0] == c.index and weighted.largest_clique_entries == 200
    assert graph.clique_tree().largest_clique_entries == 200
    assert graph.infer("exact", max_clique_entries=200).log_z == pytest.approx(np.log(2 * 10**3))


def test_the_prediction_counts_every_clique_table():
    graph = GRAPHS[3]
    tree = graph.clique_tree()
    states = graph.compile().num_states
    entries = [float(np.prod(states[clique])) for clique in tree.cliques]
    assert tree.total_entries == sum(entries)
    assert tree.largest_clique_entries == max(entries)
    separators = sum(e / states[clique[0]] for e, clique in zip(entries, tree.cliques))
    assert tree.predicted_bytes == 8 * (2 * sum(entries) + separators + 2 * max(entries))


def test_the_same_seed_gives_the_same_order():
    graph = GRAPHS[10]
    first = graph.clique_tree(EliminationConfig(seed=5))
    graph.compile().derived.clear()
    assert np.array_equal(first.order, graph.clique_tree(EliminationConfig(seed=5)).order)


def test_a_refusal_names_the_predicted_entries_and_bytes_before_allocating():
    """A 6 x 6 grid of 5-state variables needs cliques of 5**7 entries at best; the tree search under a
    limit of 10**4 refuses it (``infer`` would condition instead), and the message says how much the
    best order found needs."""
    graph = FactorGraph()
    cells = [[graph.add_variable(f"v{r}{c}", 5) for c in range(6)] for r in range(6)]
    for r in range(6):
        for c in range(6):
            if c < 5:
                graph.add_factor((cells[r][c], cells[r][c + 1]), np.ones((5, 5)))
            if r < 5:
                graph.add_factor((cells[r][c], cells[r + 1][c]), np.ones((5, 5)))
    layout, names = graph.compile(), [v.name for v in graph.variables]
    with pytest.raises(ValueError, match=r"clique table of [\d.e+]+ entries \([\d.e+-]+ GiB\) over \d+ variables"):
        fitting_clique_tree(layout, EliminationConfig(), 10**4, names)
    tree = graph.clique_tree()
    with pytest.raises(ValueError, match=f"{tree.predicted_bytes / 2**30:.3g} GiB of tables in all"):
        fitting_clique_tree(layout, EliminationConfig(), int(tree.largest_clique_entries) - 1, names)
    assert fitting_clique_tree(layout, EliminationConfig(), int(tree.largest_clique_entries), names) is tree


def test_bad_elimination_options_are_refused():
    with pytest.raises(ValueError, match="unknown heuristics"):
        EliminationConfig(heuristics=("min_fil",))
    with pytest.raises(ValueError, match="restarts must be"):
        EliminationConfig(restarts=-1)
    with pytest.raises(TypeError, match="elimination must be an EliminationConfig"):
        GRAPHS[0].infer("exact", elimination="min_fill")


SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(graph=loopy_graphs())
def test_every_heuristic_gives_the_enumerated_marginals_and_log_z(graph):
    """Only the order changes, so each single heuristic gives the exact answer (tolerance as in
    test_exact_brute_force: the same arithmetic in a different order)."""
    p = joint(graph)
    for heuristic in HEURISTICS:
        result = graph.infer("exact", elimination=EliminationConfig(heuristics=(heuristic,), restarts=2))
        assert result.possible == (p.sum() > 0)
        if not result.possible:
            continue
        assert result.log_z == pytest.approx(np.log(p.sum()), abs=1e-9)
        for v in graph.variables:
            np.testing.assert_allclose(result.marginal(v), marginal(p, (v.index,)), atol=1e-9, rtol=0)


def pedigree_11() -> FactorGraph:
    """UAI 2014 ``Pedigree_11`` (public ``mroavi/uai``, ``uai2014/MAR``) with its evidence."""
    graph = io.read_uai(DATA / "Pedigree_11.uai")
    for name, state in io.read_evidence(DATA / "Pedigree_11.uai.evid", graph).items():
        graph.observe(name, state)
    return graph


def test_pedigree_11_runs_exactly_with_an_eighth_of_the_default_limit():
    """Plain min-fill needs a 25-variable clique of 3.36e7 entries here (refused under 2**22, as the
    engine's only order was before); the search finds 21 variables / 2.1e6 entries. The answer is the
    published one: log10 Z = -17.2155 (printed to 4 decimals) and the MAR marginals (6 digits)."""
    graph = pedigree_11()
    assert graph.clique_tree(PLAIN_MIN_FILL).largest_clique_entries == 2**25
    result = graph.infer("exact", max_clique_entries=2**22)
    assert result.log_z == pytest.approx(io.read_partition(DATA / "Pedigree_11.uai.PR"), abs=1e-4 * np.log(10.0))
    published = io.read_marginals(DATA / "Pedigree_11.uai.MAR")
    for v, expected in zip(graph.variables, published):
        np.testing.assert_allclose(result.marginal(v), expected, atol=1e-5)
