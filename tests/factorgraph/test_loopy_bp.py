"""Loopy belief propagation on graphs with cycles: fixed points, schedules, damping.

Tolerances: messages converge to ``tol = 1e-12``, and the beliefs of two runs converged that far
agree to about ``1e-10`` (a contraction's error in the beliefs is a small multiple of its last
message change); 1e-8 is used throughout, far below any difference between distinct fixed points.
"""

import itertools

import numpy as np
import pytest
from reference_graphs import SPINS, ising_grid, joint, random_table

from aifgraph.factorgraph import FactorGraph

TOLERANCE = 1e-8
CONVERGED = dict(tol=1e-12, max_iters=2000)


def ring(tables) -> FactorGraph:
    """A single cycle x0 - x1 - ... - x{n-1} - x0; ``tables[i]`` is over ``(x_i, x_{i+1 mod n})``."""
    graph = FactorGraph()
    n = len(tables)
    variables = [graph.add_variable(f"x{i}", tables[i].shape[0]) for i in range(n)]
    for i, table in enumerate(tables):
        graph.add_factor((variables[i], variables[(i + 1) % n]), table)
    return graph


def frustrated_complete_graph() -> FactorGraph:
    """K4 with antiferromagnetic couplings J = -1 and small seeded fields: undamped parallel BP
    oscillates with period two here (found by search, seed 0), damped or serial BP converges."""
    rng = np.random.default_rng(0)
    graph = FactorGraph()
    spins = [graph.add_variable(f"s{i}", 2) for i in range(4)]
    for s in spins:
        graph.add_factor((s,), np.exp(0.5 * rng.normal() * SPINS))
    for a, b in itertools.combinations(spins, 2):
        graph.add_factor((a, b), np.exp(-1.0 * np.outer(SPINS, SPINS)))
    return graph


def beliefs(result, graph):
    return np.concatenate([result.marginal(v) for v in graph.variables])


def test_parallel_bp_converges_on_a_weakly_coupled_ising_grid():
    result = ising_grid(3, 4, seed=1).infer("bp", **CONVERGED)
    assert result.converged
    assert result.max_change <= 1e-12
    assert result.iterations < 2000


def test_converged_beliefs_are_locally_consistent():
    """At a BP fixed point every factor belief marginalises to the beliefs of its variables."""
    graph = ising_grid(3, 3, seed=2, coupling_scale=1.0)
    result = graph.infer("bp", **CONVERGED)
    for factor in graph.factors:
        belief = result.factor_marginal(factor)
        for axis, v in enumerate(factor.variables):
            others = tuple(i for i in range(belief.ndim) if i != axis)
            np.testing.assert_allclose(belief.sum(axis=others), result.marginal(v), atol=TOLERANCE)


def test_single_cycle_beliefs_are_products_of_principal_eigenvectors():
    """On one cycle, the messages arriving at x0 from either side converge to the principal left
    and right eigenvectors of the transfer matrix M = T_0 T_1 ... T_{n-1} (Weiss 2000), so the
    BP belief of x0 is their normalised elementwise product (not the exact marginal diag(M)/tr M)."""
    rng = np.random.default_rng(3)
    tables = [2.0 * np.eye(3) + rng.random((3, 3)) for _ in range(4)]  # strong coupling: BP is visibly off
    result = ring(tables).infer("bp", **CONVERGED)
    transfer = np.linalg.multi_dot(tables)
    values, right = np.linalg.eig(transfer)
    values_left, left = np.linalg.eig(transfer.T)
    r = np.abs(right[:, np.argmax(values.real)].real)
    l_ = np.abs(left[:, np.argmax(values_left.real)].real)
    expected = r * l_ / np.dot(r, l_)
    np.testing.assert_allclose(result.marginal("x0"), expected, atol=TOLERANCE)
    exact = np.diag(transfer) / np.trace(transfer)
    assert np.max(np.abs(expected - exact)) > 1e-3, "the test case must tell BP from the exact marginal"


def test_max_product_on_a_single_cycle_finds_the_map_assignment():
    """A converged max-product fixed point with unique maxima is the MAP on a single cycle
    (Weiss and Freeman 2001)."""
    rng = np.random.default_rng(4)
    graph = ring([0.1 + rng.random((3, 3)) for _ in range(5)])
    result = graph.infer("bp", semiring="max", **CONVERGED)
    p = joint(graph)
    best = np.unravel_index(np.argmax(p), p.shape)
    assert result.converged
    assert result.map_state() == {f"x{i}": int(s) for i, s in enumerate(best)}
    assert result.log_z == pytest.approx(np.log(p.max()), abs=1e-12)


def test_parallel_and_serial_schedules_reach_the_same_fixed_point():
    graph = ising_grid(3, 3, seed=5, coupling_scale=1.0)
    parallel = graph.infer("bp", schedule="parallel", **CONVERGED)
    serial = graph.infer("bp", schedule="serial", **CONVERGED)
    assert parallel.converged and serial.converged
    np.testing.assert_allclose(beliefs(serial, graph), beliefs(parallel, graph), atol=TOLERANCE)
    assert serial.log_z == pytest.approx(parallel.log_z, abs=TOLERANCE)


def test_serial_schedule_needs_fewer_sweeps_than_parallel():
    """Gauss-Seidel sweeps use the messages of the same sweep, so information crosses the grid faster."""
    graph = ising_grid(4, 4, seed=6, coupling_scale=1.0)
    parallel = graph.infer("bp", schedule="parallel", **CONVERGED)
    serial = graph.infer("bp", schedule="serial", **CONVERGED)
    assert serial.iterations < parallel.iterations


def test_damping_keeps_the_fixed_point():
    graph = ising_grid(3, 3, seed=7, coupling_scale=1.0)
    undamped = graph.infer("bp", **CONVERGED)
    damped = graph.infer("bp", damping=0.5, **CONVERGED)
    assert undamped.converged and damped.converged
    np.testing.assert_allclose(beliefs(damped, graph), beliefs(undamped, graph), atol=TOLERANCE)


def test_undamped_parallel_bp_oscillates_on_a_frustrated_graph():
    result = frustrated_complete_graph().infer("bp", **CONVERGED)
    assert not result.converged
    assert result.max_change > 0.1, "a period-two oscillation, not slow convergence"


def test_damping_makes_bp_converge_on_a_frustrated_graph():
    graph = frustrated_complete_graph()
    damped = graph.infer("bp", damping=0.5, **CONVERGED)
    serial = graph.infer("bp", schedule="serial", **CONVERGED)
    assert damped.converged and serial.converged
    np.testing.assert_allclose(beliefs(damped, graph), beliefs(serial, graph), atol=TOLERANCE)


def test_loopy_log_z_is_minus_the_bethe_free_energy():
    result = ising_grid(3, 3, seed=8).infer("bp", **CONVERGED)
    assert result.log_z == -result.bethe_free_energy
    assert result.free_energy == result.bethe_free_energy


def test_bethe_estimate_is_close_to_log_z_on_a_weakly_coupled_ising_grid():
    """Weak couplings make the Bethe approximation accurate; 1e-2 is loose on purpose (the error
    is second order in the couplings) but catches a missing or double-counted term."""
    graph = ising_grid(3, 3, seed=9, coupling_scale=0.2)
    result = graph.infer("bp", **CONVERGED)
    assert result.log_z == pytest.approx(np.log(joint(graph).sum()), abs=1e-2)


def test_zero_messages_on_a_cycle_give_no_nan():
    """A cycle whose tables forbid most states: messages with zeros must stay finite."""
    rng = np.random.default_rng(10)
    tables = [random_table(rng, (3, 3), zero_fraction=0.5) + np.eye(3) for _ in range(4)]
    graph = ring(tables)
    result = graph.infer("bp", **CONVERGED)
    values = beliefs(result, graph)
    assert np.all(np.isfinite(values)) and np.isfinite(result.log_z)
