"""The chain algorithms against brute-force enumeration of every state path of short chains.

Each example is a random chain (T <= 5 steps, N <= 4 states, 2 or 3 actions) whose transitions and
likelihoods contain zeros, so impossible states, impossible steps and exact ties all occur. The
enumeration computes ``p(z, x | a)`` for all ``N**T`` paths; every quantity is a sum or a maximum
over them. Tolerance 1e-9: float64 rounding over at most five normalised products of numbers in
[0, 1] is ~1e-15; 1e-9 still catches any wrong term.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aifgraph.factorgraph.chain import (
    backward,
    expected_transition_counts,
    forward,
    pairwise_marginals,
    smooth,
    viterbi,
)
from aifgraph.factorgraph.semiring import MAX, SUM

TOLERANCE = 1e-9
EXAMPLES = settings(max_examples=60, deadline=None)


def random_chain(seed: int, with_blocks: bool):
    """A random chain problem; transitions and likelihoods are ~30% zeros."""
    rng = np.random.default_rng(seed)
    num_actions = int(rng.integers(2, 4))
    num_states = int(rng.integers(1, 5))
    num_steps = int(rng.integers(1, 6))
    shape = (num_actions, num_states, num_states)
    transitions = rng.random(shape) * (rng.random(shape) > 0.3)
    sums = transitions.sum(axis=2, keepdims=True)
    transitions = np.divide(transitions, sums, out=np.zeros_like(transitions), where=sums > 0)
    initial = rng.random(num_states) + 0.1
    initial /= initial.sum()
    likelihoods = rng.random((num_steps, num_states)) * (rng.random((num_steps, num_states)) > 0.3)
    actions = rng.integers(0, num_actions, num_steps)
    blocks = None
    if with_blocks:
        starts = rng.integers(0, num_states, num_steps)
        stops = starts + 1 + rng.integers(0, num_states - starts)
        blocks = np.stack([starts, stops], axis=1)
    return dict(transitions=transitions, actions=actions, initial=initial, likelihoods=likelihoods, blocks=blocks)


def evidence(problem) -> np.ndarray:
    """The likelihoods with the blocks applied as a 0/1 mask: what block mode must mean."""
    likelihoods = problem["likelihoods"].copy()
    if problem["blocks"] is not None:
        mask = np.zeros_like(likelihoods)
        for t, (start, stop) in enumerate(problem["blocks"]):
            mask[t, start:stop] = 1.0
        likelihoods *= mask
    return likelihoods


def enumerate_paths(problem, num_steps=None):
    """All paths over the first ``num_steps`` steps (default all) and their ``p(z, x_{0:num_steps-1})``."""
    transitions, actions, initial = problem["transitions"], problem["actions"], problem["initial"]
    likelihoods = evidence(problem)
    num_states = initial.shape[0]
    num_steps = likelihoods.shape[0] if num_steps is None else num_steps
    paths = np.array(list(itertools.product(range(num_states), repeat=num_steps)), dtype=np.int64)
    weights = initial[paths[:, 0]] * likelihoods[0, paths[:, 0]]
    for t in range(1, num_steps):
        weights = weights * transitions[actions[t - 1], paths[:, t - 1], paths[:, t]] * likelihoods[t, paths[:, t]]
    return paths, weights


def unary_totals(paths, weights, num_states, eliminate):
    out = np.zeros((paths.shape[1], num_states))
    for t in range(paths.shape[1]):
        for z in range(num_states):
            chosen = weights[paths[:, t] == z]
            out[t, z] = eliminate(chosen) if chosen.size else 0.0
    return out


def possible(problem) -> bool:
    return enumerate_paths(problem)[1].sum() > 0


def inputs(problem):
    return {k: problem[k] for k in ("transitions", "actions", "initial", "likelihoods", "blocks")}


chains = st.builds(random_chain, st.integers(0, 2**32 - 1), st.booleans())


@EXAMPLES
@given(chains)
def test_log_likelihood_is_the_log_of_the_total_path_probability(problem):
    paths, weights = enumerate_paths(problem)
    if weights.sum() == 0:
        with pytest.raises(ValueError, match="impossible"):
            forward(**inputs(problem))
        return
    result = forward(**inputs(problem))
    assert result.log_likelihood == pytest.approx(np.log(weights.sum()), abs=TOLERANCE)


@EXAMPLES
@given(chains)
def test_filtered_beliefs_are_the_normalised_prefix_sums(problem):
    if not possible(problem):
        return
    result = forward(**inputs(problem))
    num_states = problem["initial"].shape[0]
    for t in range(problem["actions"].shape[0]):
        paths, weights = enumerate_paths(problem, t + 1)
        last = np.bincount(paths[:, t], weights=weights, minlength=num_states)
        np.testing.assert_allclose(result.messages.dense()[t], last / last.sum(), atol=TOLERANCE)
        assert result.log_normalisers[: t + 1].sum() == pytest.approx(np.log(weights.sum()), abs=TOLERANCE)


@EXAMPLES
@given(chains)
def test_smoothed_marginals_are_the_normalised_path_sums(problem):
    if not possible(problem):
        return
    paths, weights = enumerate_paths(problem)
    expected = unary_totals(paths, weights, problem["initial"].shape[0], np.sum) / weights.sum()
    result = smooth(**inputs(problem))
    np.testing.assert_allclose(result.marginals.dense(), expected, atol=TOLERANCE)


@EXAMPLES
@given(chains)
def test_backward_times_forward_is_the_smoothed_marginal(problem):
    if not possible(problem):
        return
    paths, weights = enumerate_paths(problem)
    expected = unary_totals(paths, weights, problem["initial"].shape[0], np.sum) / weights.sum()
    fw = forward(**inputs(problem))
    given_inputs = inputs(problem)
    del given_inputs["initial"]
    bw = backward(**given_inputs, log_normalisers=fw.log_normalisers)
    np.testing.assert_allclose(fw.messages.dense() * bw.dense(), expected, atol=TOLERANCE)


@EXAMPLES
@given(chains)
def test_max_marginals_are_the_best_path_through_each_state(problem):
    if not possible(problem):
        return
    paths, weights = enumerate_paths(problem)
    expected = unary_totals(paths, weights, problem["initial"].shape[0], np.max) / weights.max()
    result = smooth(**inputs(problem), semiring=MAX)
    np.testing.assert_allclose(result.marginals.dense(), expected, atol=TOLERANCE)
    assert result.log_likelihood == pytest.approx(np.log(weights.max()), abs=TOLERANCE)


def pairwise_totals(problem, eliminate):
    paths, weights = enumerate_paths(problem)
    num_steps, num_states = paths.shape[1], problem["initial"].shape[0]
    out = np.zeros((max(num_steps - 1, 0), num_states, num_states))
    for t in range(num_steps - 1):
        for i, j in itertools.product(range(num_states), repeat=2):
            chosen = weights[(paths[:, t] == i) & (paths[:, t + 1] == j)]
            out[t, i, j] = eliminate(chosen) if chosen.size else 0.0
    return out, weights


@EXAMPLES
@given(chains)
def test_pairwise_marginals_are_the_normalised_path_sums(problem):
    if not possible(problem):
        return
    totals, weights = pairwise_totals(problem, np.sum)
    result = pairwise_marginals(smooth(**inputs(problem)))
    np.testing.assert_allclose(result, totals / weights.sum(), atol=TOLERANCE)


@EXAMPLES
@given(chains)
def test_pairwise_max_marginals_are_the_best_path_through_each_pair(problem):
    if not possible(problem):
        return
    totals, weights = pairwise_totals(problem, np.max)
    result = pairwise_marginals(smooth(**inputs(problem), semiring=MAX))
    np.testing.assert_allclose(result, totals / weights.max(), atol=TOLERANCE)


@EXAMPLES
@given(chains)
def test_expected_transition_counts_sum_pairwise_marginals_by_action(problem):
    if not possible(problem):
        return
    totals, weights = pairwise_totals(problem, np.sum)
    expected = np.zeros(problem["transitions"].shape)
    for t, a in enumerate(problem["actions"][:-1]):
        expected[a] += totals[t] / weights.sum()
    result = expected_transition_counts(smooth(**inputs(problem)))
    np.testing.assert_allclose(result, expected, atol=TOLERANCE)


@EXAMPLES
@given(chains, st.one_of(st.none(), st.integers(0, 2**32 - 1)))
def test_viterbi_path_attains_the_maximum_path_probability(problem, seed):
    paths, weights = enumerate_paths(problem)
    if weights.sum() == 0:
        with pytest.raises(ValueError, match="impossible"):
            viterbi(**inputs(problem), rng=seed)
        return
    path, log_max = viterbi(**inputs(problem), rng=seed)
    assert log_max == pytest.approx(np.log(weights.max()), abs=TOLERANCE)
    value_of_path = weights[np.flatnonzero((paths == path).all(axis=1))[0]]
    assert np.log(value_of_path) == pytest.approx(np.log(weights.max()), abs=TOLERANCE)


@EXAMPLES
@given(st.integers(0, 2**32 - 1))
def test_block_evidence_is_a_zero_one_likelihood_mask(seed):
    problem = random_chain(seed, with_blocks=True)
    problem["likelihoods"] = np.ones_like(problem["likelihoods"])
    if not possible(problem):
        return
    masked = dict(inputs(problem), likelihoods=evidence(problem), blocks=None)
    blocks_only = dict(inputs(problem), likelihoods=None)
    for semiring in (SUM, MAX):
        dense_result, block_result = smooth(**masked, semiring=semiring), smooth(**blocks_only, semiring=semiring)
        assert block_result.log_likelihood == pytest.approx(dense_result.log_likelihood, abs=TOLERANCE)
        np.testing.assert_allclose(block_result.marginals.dense(), dense_result.marginals.dense(), atol=TOLERANCE)
    np.testing.assert_allclose(expected_transition_counts(smooth(**blocks_only)),
                               expected_transition_counts(smooth(**masked)), atol=TOLERANCE)
