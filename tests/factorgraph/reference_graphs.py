"""What the engine tests compare against and build on: the brute-force joint, and small graphs.

The joint is enumerated as one dense array over every variable (axis ``i`` = variable ``i``), the
product of every table and every evidence vector, linear space, unnormalised.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import strategies as st

from aifgraph.factorgraph import FactorGraph

_LETTERS = "abcdefghijklmnopqrstuvwxyz"
SPINS = np.array([-1.0, 1.0])


def joint(graph: FactorGraph) -> np.ndarray:
    """The unnormalised joint, shape ``tuple(v.num_states for v in graph.variables)``."""
    variables = graph.variables
    everything = _LETTERS[: len(variables)]
    result = np.ones(tuple(v.num_states for v in variables))
    for factor in graph.factors:
        axes = "".join(_LETTERS[v.index] for v in factor.variables)
        result = np.einsum(f"{everything},{axes}->{everything}", result, factor.table)
    for v in variables:
        evidence = graph.evidence(v)
        if evidence is not None:
            result = np.einsum(f"{everything},{_LETTERS[v.index]}->{everything}", result, evidence)
    return result


def marginal(table: np.ndarray, axes: tuple[int, ...]) -> np.ndarray:
    """The normalised marginal of ``table`` over ``axes`` (in that order)."""
    others = tuple(i for i in range(table.ndim) if i not in axes)
    kept = table.sum(axis=others)
    order = np.argsort(np.argsort(axes))
    return np.transpose(kept, order) / table.sum()


def factor_marginal(p: np.ndarray, factor) -> np.ndarray:
    """The enumerated belief over ``factor``'s axes (a repeated variable's belief on its diagonal)."""
    distinct = list(dict.fromkeys(v.index for v in factor.variables))
    reduced = marginal(p, tuple(distinct))
    full = np.zeros(factor.shape)
    index = np.indices(full.shape)
    on_diagonal = np.ones(full.shape, dtype=bool)
    for axis, v in enumerate(factor.variables):
        first = [u.index for u in factor.variables].index(v.index)
        on_diagonal &= index[axis] == index[first]
    picks = tuple(index[[u.index for u in factor.variables].index(v)] for v in distinct)
    full[on_diagonal] = reduced[picks][on_diagonal]
    return full


def assert_log_z(result, p: np.ndarray, tolerance: float) -> None:
    """A sum-product ``result``'s ``possible`` and ``log_z`` against the enumerated joint ``p``."""
    assert result.possible == (p.sum() > 0)
    if result.possible:
        assert result.log_z == pytest.approx(np.log(p.sum()), abs=tolerance)
    else:
        assert result.log_z == -np.inf


def assert_map(result, graph: FactorGraph, p: np.ndarray, tolerance: float) -> None:
    """A max-product ``result``'s MAP attains the enumerated maximum of ``p`` (values, not states, are
    compared: with zeros and clamps, several assignments can tie), and its ``log_z`` is that maximum's log."""
    assert result.possible == (p.max() > 0)
    if not result.possible:
        return
    state = result.map_state()
    value = p[tuple(state[v.name] for v in graph.variables)]
    assert np.log(value) == pytest.approx(np.log(p.max()), abs=tolerance)
    assert result.log_z == pytest.approx(np.log(p.max()), abs=tolerance)


def random_table(rng: np.random.Generator, shape: tuple[int, ...], zero_fraction: float) -> np.ndarray:
    """Uniform(0, 1] entries, each set to 0 with probability ``zero_fraction``."""
    values = 1.0 - rng.random(shape)
    return values * (rng.random(shape) >= zero_fraction)


@st.composite
def tree_graphs(draw, max_variables: int = 8, evidence: bool = True):
    """A random forest of up to ``max_variables`` variables with 2-4 states.

    Each variable after the first joins an earlier one through a pairwise factor, or with the next
    variable through a ternary factor; axis orders are shuffled; some variables get a unary factor,
    some a clamp or soft evidence. Tables have zeros (with zero_fraction 0.3). Some variables may
    start a new tree.
    """
    n = draw(st.integers(1, max_variables))
    seed = draw(st.integers(0, 2**32 - 1))
    zero_fraction = draw(st.sampled_from([0.0, 0.3]))
    rng = np.random.default_rng(seed)
    graph = FactorGraph()
    variables = [graph.add_variable(f"x{i}", int(rng.integers(2, 5))) for i in range(n)]
    i = 1
    while i < n:
        if rng.random() < 0.1:
            i += 1
            continue
        parent = variables[rng.integers(i)]
        scope = [parent, variables[i]]
        if i + 1 < n and rng.random() < 0.3:
            scope.append(variables[i + 1])
        scope = [scope[j] for j in rng.permutation(len(scope))]
        graph.add_factor(scope, random_table(rng, tuple(v.num_states for v in scope), zero_fraction))
        i += len(scope) - 1
    for v in variables:
        if rng.random() < 0.4:
            graph.add_factor([v], random_table(rng, (v.num_states,), zero_fraction))
    if evidence:
        for v in variables:
            kind = rng.random()
            if kind < 0.15:
                graph.observe(v, int(rng.integers(v.num_states)))
            elif kind < 0.3:
                graph.observe(v, 0.1 + rng.random(v.num_states) * 3.0)
    return graph


def ising_grid(rows: int, cols: int, seed: int, coupling_scale: float = 0.5) -> FactorGraph:
    """A binary Ising grid: unary factors ``exp(h s)``, pairwise ``exp(J s s')``, ``h ~ N(0, 1)``,
    ``J ~ N(0, coupling_scale^2)``, seeded."""
    rng = np.random.default_rng(seed)
    graph = FactorGraph()
    nodes = {(r, c): graph.add_variable(f"s{r}{c}", 2) for r in range(rows) for c in range(cols)}
    for node in nodes.values():
        graph.add_factor((node,), np.exp(rng.normal() * SPINS))
    for (r, c), node in nodes.items():
        for neighbour in ((r + 1, c), (r, c + 1)):
            if neighbour in nodes:
                coupling = coupling_scale * rng.normal()
                graph.add_factor((node, nodes[neighbour]), np.exp(coupling * np.outer(SPINS, SPINS)))
    return graph


@st.composite
def loopy_graphs(draw, max_variables: int = 6, max_factors: int = 6):
    """A random graph of 2 to ``max_variables`` variables (1-3 states), always with a cycle.

    A ring of pairwise factors ``(x0, x1), (x1, x2), ..., (x_{n-1}, x0)`` (two factors over
    ``(x0, x1)`` when ``n = 2``) closes the cycle; then up to ``max_factors`` more factors with 1-3
    axes over random variables (now and then one variable on two axes). Tables have zeros (zero_fraction 0, 0.3 or 0.6); some variables get a clamp or soft evidence; then up
    to three growths of random variables by 1-2 states, each with a "zero", "uniform" or random
    positive fill, so inference runs on grown tables.
    """
    n = draw(st.integers(2, max_variables))
    seed = draw(st.integers(0, 2**32 - 1))
    zero_fraction = draw(st.sampled_from([0.0, 0.3, 0.6]))
    rng = np.random.default_rng(seed)
    graph = FactorGraph()
    variables = [graph.add_variable(f"x{i}", int(rng.integers(1, 4))) for i in range(n)]
    for i in range(n):
        scope = (variables[i], variables[(i + 1) % n])
        graph.add_factor(scope, random_table(rng, tuple(v.num_states for v in scope), zero_fraction))
    for _ in range(int(rng.integers(0, max_factors + 1))):
        arity = int(rng.integers(1, 4))
        scope = [variables[i] for i in rng.choice(n, size=min(arity, n), replace=False)]
        if rng.random() < 0.1:
            scope.append(scope[0])
        graph.add_factor(scope, random_table(rng, tuple(v.num_states for v in scope), zero_fraction))
    for v in variables:
        kind = rng.random()
        if kind < 0.15:
            graph.observe(v, int(rng.integers(v.num_states)))
        elif kind < 0.3:
            graph.observe(v, 0.1 + rng.random(v.num_states) * 3.0)
    for _ in range(int(rng.integers(0, 4))):
        v = variables[rng.integers(n)]
        k = int(rng.integers(1, 3))
        fill = ["zero", "uniform", "random"][rng.integers(3)]
        if fill == "random":
            fill = {f.name: _random_slab(rng, f, v, k) for f in graph.factors_of(v) if len(f.axes_of(v)) == 1}
        graph.grow(v, k, fill=fill)
    return graph


def _random_slab(rng: np.random.Generator, factor, variable, k: int) -> np.ndarray:
    """Uniform(0, 1] values for the slab ``factor`` gains when ``variable`` grows by ``k``."""
    shape = list(factor.shape)
    shape[factor.axes_of(variable)[0]] = k
    return 1.0 - rng.random(tuple(shape))
