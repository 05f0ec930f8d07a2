"""Mean-field coordinate ascent: the bound, the exact case, the fixed-point equations, monotonicity."""

import numpy as np
import pytest
from reference_graphs import ising_grid, joint, random_table

from aifgraph.factorgraph import FactorGraph

CONVERGED = dict(tol=1e-13, max_iters=5000)
LETTERS = "abcdefghijklmnopqrstuvwxyz"


def positive_loopy_graph(seed: int) -> FactorGraph:
    """A triangle of 3-state variables with a ternary factor on top: cycles and mixed arities."""
    rng = np.random.default_rng(seed)
    graph = FactorGraph()
    x, y, z = (graph.add_variable(name, 3) for name in "xyz")
    for scope in ((x, y), (y, z), (z, x), (x, y, z), (x,)):
        graph.add_factor(scope, 0.1 + rng.random(tuple(v.num_states for v in scope)))
    graph.observe(z, 0.5 + rng.random(3))
    return graph


@pytest.mark.parametrize("seed", range(5))
def test_minus_free_energy_is_a_lower_bound_on_log_z(seed):
    graph = positive_loopy_graph(seed)
    result = graph.infer("meanfield", **CONVERGED)
    assert result.converged
    assert -result.free_energy <= np.log(joint(graph).sum())
    assert result.log_z == -result.free_energy


def test_minus_free_energy_is_a_lower_bound_on_an_ising_grid():
    graph = ising_grid(3, 3, seed=1, coupling_scale=1.0)
    result = graph.infer("meanfield", **CONVERGED)
    assert result.log_z <= np.log(joint(graph).sum())


def test_mean_field_is_exact_on_a_fully_factorised_model():
    """Only unary factors and evidence: q is the exact posterior and -F equals log Z (1e-12: sums
    of a few logs)."""
    rng = np.random.default_rng(2)
    graph = FactorGraph()
    variables = [graph.add_variable(f"x{i}", d) for i, d in enumerate((2, 3, 4))]
    for v in variables:
        graph.add_factor((v,), random_table(rng, (v.num_states,), zero_fraction=0.3) + 0.01)
        graph.add_factor((v,), 0.5 + rng.random(v.num_states))
    graph.observe(variables[1], np.array([0.2, 0.0, 3.0]))
    result = graph.infer("meanfield", **CONVERGED)
    p = joint(graph)
    assert result.log_z == pytest.approx(np.log(p.sum()), abs=1e-12)
    for v in variables:
        others = tuple(i for i in range(p.ndim) if i != v.index)
        np.testing.assert_allclose(result.marginal(v), p.sum(axis=others) / p.sum(), atol=1e-12)


def test_fixed_point_satisfies_the_mean_field_equations():
    """q_i is proportional to e_i exp(sum_a E_{q_-i}[ln f_a]); expectations by explicit einsum."""
    graph = positive_loopy_graph(3)
    result = graph.infer("meanfield", **CONVERGED)
    q = {v.name: result.marginal(v) for v in graph.variables}
    for v in graph.variables:
        logits = np.log(graph.evidence(v)) if graph.evidence(v) is not None else np.zeros(v.num_states)
        for factor in graph.factors_of(v):
            axes = "".join(LETTERS[u.index] for u in factor.variables)
            others = [u for u in factor.variables if u is not v]
            subscripts = ",".join([axes] + [LETTERS[u.index] for u in others])
            logits = logits + np.einsum(
                f"{subscripts}->{LETTERS[v.index]}", np.log(factor.table), *(q[u.name] for u in others)
            )
        expected = np.exp(logits - logits.max())
        np.testing.assert_allclose(q[v.name], expected / expected.sum(), atol=1e-10)


def test_free_energy_never_increases_from_sweep_to_sweep():
    """Coordinate ascent; 1e-12 allows for rounding once the iteration has converged."""
    graph = ising_grid(3, 3, seed=4, coupling_scale=1.5)
    energies = [graph.infer("meanfield", max_iters=n, tol=0.0).free_energy for n in range(1, 15)]
    assert np.all(np.diff(energies) <= 1e-12)


def test_zero_table_entries_give_finite_free_energy_and_no_nan():
    rng = np.random.default_rng(5)
    graph = FactorGraph()
    x, y = graph.add_variable("x", 3), graph.add_variable("y", 3)
    graph.add_factor((x, y), random_table(rng, (3, 3), zero_fraction=0.5) + np.eye(3))
    graph.add_factor((x,), np.array([0.0, 1.0, 2.0]))
    result = graph.infer("meanfield", **CONVERGED)
    assert np.isfinite(result.free_energy)
    assert np.all(np.isfinite(result.marginal(x))) and result.marginal(x)[0] == pytest.approx(0.0, abs=1e-200)


def test_mean_field_factor_marginals_are_products_of_variable_marginals():
    graph = positive_loopy_graph(6)
    result = graph.infer("meanfield", **CONVERGED)
    factor = graph.factor("f(x,y,z)")
    expected = np.einsum("a,b,c->abc", result.marginal("x"), result.marginal("y"), result.marginal("z"))
    np.testing.assert_allclose(result.factor_marginal(factor), expected, atol=1e-15)
    assert result.bethe_free_energy is None
