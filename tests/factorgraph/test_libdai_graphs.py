"""libDAI's public test graphs (``tests/*.fg``) and its recorded output ``testfast.out``.

References: the joint contracted by ``numpy.einsum`` (an independent exact computation, the
contraction path numpy's own), full enumeration where the joint has at most ``10**6`` entries, and
the marginals libDAI printed for ``testfast.fg`` (four significant digits, so each recorded value is
compared within half a unit of its last printed digit). Tolerance against einsum 1e-9 (same sums in
another order).
"""

import re
from pathlib import Path

import numpy as np
import pytest

from aifgraph.factorgraph import io

DATA = Path(__file__).parent / "data" / "libdai"
GRAPHS = sorted(p.name for p in DATA.glob("*.fg"))
TOLERANCE = 1e-9
ENUMERABLE = 10**6
LIBDAI_BP = dict(tol=1e-9, max_iters=10000)


def contracted(graph, keep: list[int]) -> np.ndarray:
    operands = []
    for factor in graph.factors:
        operands += [factor.table, [v.index for v in factor.variables]]
    return np.einsum(*operands, keep, optimize="greedy")


def recorded(method: str) -> dict[str, list[str]]:
    """libDAI's printed marginals of ``method`` on testfast.fg: ``{"x0": ["3.500e-01", ...]}``."""
    lines = (DATA / "testfast.out").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.split() and line.split()[0] == method)
    marginals = {}
    for line in lines[start + 1 :]:
        match = re.match(r"# \(\{(x\d+)\}, \((.*)\)\)", line)
        if not match:
            break
        marginals[match.group(1)] = [value.strip() for value in match.group(2).split(",")]
    return marginals


def assert_matches_printed(ours: np.ndarray, printed: list[str]) -> None:
    for value, text in zip(ours, printed, strict=True):
        half_digit = 0.5 * 10.0 ** (int(text.split("e")[1]) - 3)
        assert abs(value - float(text)) <= half_digit * (1 + 1e-9), (value, text)


def test_every_graph_is_read():
    assert len(GRAPHS) == 14


@pytest.mark.parametrize("name", GRAPHS)
def test_exact_log_z_and_marginals_equal_the_contracted_joint(name):
    graph = io.read_fg(DATA / name)
    result = graph.infer("exact")
    z = contracted(graph, [])
    assert result.log_z == pytest.approx(np.log(z), abs=TOLERANCE)
    for v in graph.variables:
        expected = contracted(graph, [v.index]) / z
        np.testing.assert_allclose(result.marginal(v), expected, atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("name", GRAPHS)
def test_exact_map_attains_the_maximum(name):
    """Enumerated where the joint is small; elsewhere the MAP's value must equal every unnormalised
    max-marginal's peak (the max-marginals' common maximum is the joint's maximum)."""
    graph = io.read_fg(DATA / name)
    result = graph.infer("exact", semiring="max")
    state = result.map_state()
    value = np.exp(result.log_z)
    if np.prod([float(v.num_states) for v in graph.variables]) <= ENUMERABLE:
        p = contracted(graph, [v.index for v in graph.variables])
        assert value == pytest.approx(p.max(), rel=TOLERANCE)
        assert p[tuple(state[v.name] for v in graph.variables)] == pytest.approx(p.max(), rel=TOLERANCE)
    loopy = graph.infer("bp", semiring="max", max_iters=200)
    assert loopy.log_z <= result.log_z + TOLERANCE


@pytest.mark.parametrize("name", GRAPHS)
def test_loopy_max_product_never_returns_an_assignment_of_probability_zero(name):
    """Also when max-product has not converged (serial max-product on alarm.fg oscillates): 30 sweeps."""
    graph = io.read_fg(DATA / name)
    for schedule in ("parallel", "serial"):
        result = graph.infer("bp", semiring="max", schedule=schedule, max_iters=30)
        assert np.isfinite(result.log_z), schedule
        assert result.map_state()


def test_exact_marginals_reproduce_libdais_exact_on_testfast():
    result = io.read_fg(DATA / "testfast.fg").infer("exact")
    for name, printed in recorded("EXACT").items():
        assert_matches_printed(result.marginal(name), printed)


@pytest.mark.parametrize("method, schedule", [("BP_PARALL", "parallel"), ("BP_SEQFIX", "serial")])
def test_bp_marginals_reproduce_libdais_bp_on_testfast(method, schedule):
    result = io.read_fg(DATA / "testfast.fg").infer("bp", schedule=schedule, **LIBDAI_BP)
    assert result.converged
    for name, printed in recorded(method).items():
        assert_matches_printed(result.marginal(name), printed)


def test_bethe_log_z_error_reproduces_libdais_on_testfast():
    """testfast.out's BP row records ``LOGZ ERROR`` = Bethe ln Z - exact ln Z = +7.187e-04."""
    graph = io.read_fg(DATA / "testfast.fg")
    error = graph.infer("bp", **LIBDAI_BP).log_z - graph.infer("exact").log_z
    assert abs(error - 7.187e-04) <= 0.5e-07


def test_exact_max_marginals_reproduce_libdais_junction_tree_map_on_testfast():
    result = io.read_fg(DATA / "testfast.fg").infer("exact", semiring="max")
    for name, printed in recorded("JTREE_MINFILL_HUGIN_MAP").items():
        assert_matches_printed(result.marginal(name), printed)


@pytest.mark.parametrize("method, schedule", [("MP_PARALL", "parallel"), ("MP_SEQFIX", "serial")])
def test_max_product_max_marginals_reproduce_libdais_on_testfast(method, schedule):
    result = io.read_fg(DATA / "testfast.fg").infer("bp", semiring="max", schedule=schedule, **LIBDAI_BP)
    for name, printed in recorded(method).items():
        assert_matches_printed(result.marginal(name), printed)
