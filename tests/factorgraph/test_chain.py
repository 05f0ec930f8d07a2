"""Chain inference: the compiled step, result layout, Viterbi tie-breaking, errors.

Numbers are checked against brute-force enumeration in ``test_chain_brute_force.py``; here each
test pins one behaviour of the API.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import logsumexp

from aifgraph.factorgraph import chain_kernels
from aifgraph.factorgraph.chain import (
    backward,
    expected_transition_counts,
    forward,
    pairwise_marginals,
    smooth,
    viterbi,
)
from aifgraph.factorgraph.kernel import contract
from aifgraph.factorgraph.semiring import MAX, SUM

EXACT = 1e-12  # float64 rounding of a few dozen products and sums of numbers in [0, 1]


def random_transitions(rng, num_actions, num_states):
    transitions = rng.random((num_actions, num_states, num_states))
    return transitions / transitions.sum(axis=2, keepdims=True)


def small_problem(seed=0, num_steps=6, num_states=4, num_actions=3):
    rng = np.random.default_rng(seed)
    initial = rng.random(num_states)
    return dict(
        transitions=random_transitions(rng, num_actions, num_states),
        actions=rng.integers(0, num_actions, num_steps),
        initial=initial / initial.sum(),
        likelihoods=rng.random((num_steps, num_states)),
    )


def uniform_problem(num_steps=8, num_states=4):
    """Every path has the same probability: every Viterbi choice is an exact tie."""
    return dict(
        transitions=np.full((2, num_states, num_states), 1.0 / num_states),
        actions=np.zeros(num_steps, dtype=np.int64),
        initial=np.full(num_states, 1.0 / num_states),
        likelihoods=np.ones((num_steps, num_states)),
    )


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=lambda s: s.name)
def test_forward_step_equals_kernel_contract_on_a_transition_block(semiring):
    rng = np.random.default_rng(1)
    table = rng.random((7, 9))
    vector = rng.random(3)  # over rows 2..4
    out = np.zeros(4)  # over columns 5..8
    chain_kernels.contract_step(table.ravel(), 2 * 9 + 5, 9, 3, 4, vector, semiring.code, 1, out)
    expected = contract(table[None, 2:5, 5:9], [vector[None], None], keep=1, semiring=semiring)[0]
    np.testing.assert_allclose(out, expected, rtol=EXACT)


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=lambda s: s.name)
def test_backward_step_equals_kernel_contract_keeping_prev(semiring):
    rng = np.random.default_rng(2)
    table = rng.random((7, 9))  # (prev, next)
    message = rng.random(5)  # over next 3..7
    out = np.zeros(6)  # over prev 1..6
    chain_kernels.contract_step(table.ravel(), 1 * 9 + 3, 9, 6, 5, message, semiring.code, 0, out)
    expected = contract(table[None, 1:7, 3:8], [None, message[None]], keep=0, semiring=semiring)[0]
    np.testing.assert_allclose(out, expected, rtol=EXACT)


def test_pairwise_marginal_equals_kernel_contract_keeping_both_axes():
    problem = small_problem()
    smoothed = smooth(**problem)
    t = 2
    a = problem["actions"][t]
    alpha = smoothed.forward.messages.at(t)
    right = problem["likelihoods"][t + 1] * smoothed.backward.at(t + 1) / np.exp(smoothed.forward.log_normalisers[t + 1])
    expected = contract(problem["transitions"][a][None], [alpha[None], right[None]], keep=(0, 1))[0]
    np.testing.assert_allclose(pairwise_marginals(smoothed)[t], expected, rtol=EXACT)


def test_dense_results_are_views_of_shape_steps_by_states():
    smoothed = smooth(**small_problem())
    dense = smoothed.marginals.dense()
    assert dense.shape == (6, 4)
    assert np.shares_memory(dense, smoothed.marginals.values)


def test_block_results_hold_only_the_block_and_densify_with_zeros():
    problem = small_problem()
    blocks = np.array([[0, 2], [1, 4], [2, 3], [0, 4], [3, 4], [1, 3]])
    smoothed = smooth(**problem, blocks=blocks)
    assert smoothed.marginals.values.shape == ((blocks[:, 1] - blocks[:, 0]).sum(),)
    assert smoothed.marginals.at(1).shape == (3,)
    dense = smoothed.marginals.dense()
    assert dense[0, 2:].tolist() == [0.0, 0.0]
    np.testing.assert_allclose(dense.sum(axis=1), 1.0, rtol=EXACT)


def test_filtered_beliefs_sum_to_one_and_max_messages_peak_at_one():
    problem = small_problem()
    np.testing.assert_allclose(forward(**problem).messages.dense().sum(axis=1), 1.0, rtol=EXACT)
    np.testing.assert_allclose(forward(**problem, semiring=MAX).messages.dense().max(axis=1), 1.0, rtol=EXACT)


def test_semiring_may_be_given_by_name():
    problem = small_problem()
    assert forward(**problem, semiring="max").log_likelihood == forward(**problem, semiring=MAX).log_likelihood


def test_last_action_is_not_used():
    problem = small_problem()
    changed = dict(problem, actions=np.concatenate([problem["actions"][:-1], [(problem["actions"][-1] + 1) % 3]]))
    np.testing.assert_array_equal(smooth(**problem).marginals.values, smooth(**changed).marginals.values)


def test_pymdp_transition_layout_is_the_transpose():
    rng = np.random.default_rng(3)
    B = rng.random((4, 4, 2))
    B /= B.sum(axis=0, keepdims=True)  # pymdp: B[next, prev, action], normalised over next
    problem = dict(small_problem(num_actions=2), transitions=B.transpose(2, 1, 0))
    prior = B[:, :, problem["actions"][0]] @ forward(**problem).messages.at(0)
    belief = prior * problem["likelihoods"][1]
    np.testing.assert_allclose(forward(**problem).messages.at(1), belief / belief.sum(), rtol=EXACT)


def test_long_chain_log_likelihood_matches_log_space_recursion():
    # 3000 steps with likelihoods ~1e-3: the unnormalised probability (~1e-9000) underflows.
    rng = np.random.default_rng(4)
    num_steps, num_states = 3000, 5
    transitions = random_transitions(rng, 2, num_states)
    actions = rng.integers(0, 2, num_steps)
    initial = np.full(num_states, 1.0 / num_states)
    likelihoods = rng.random((num_steps, num_states)) * 1e-3
    log_alpha = np.log(initial) + np.log(likelihoods[0])
    for t in range(1, num_steps):
        log_alpha = logsumexp(log_alpha[:, None] + np.log(transitions[actions[t - 1]]), axis=0) + np.log(likelihoods[t])
    result = forward(transitions, actions, initial, likelihoods)
    assert result.log_likelihood == pytest.approx(logsumexp(log_alpha), rel=1e-10)  # summed rounding of 3000 logs


def test_expected_transition_counts_touch_only_the_blocks_of_consecutive_steps():
    problem = small_problem(num_states=6, num_actions=1)
    blocks = np.array([[0, 2], [2, 4], [4, 6], [0, 2], [2, 4], [4, 6]])
    counts = expected_transition_counts(smooth(**problem, blocks=blocks))[0]
    touched = np.zeros((6, 6), dtype=bool)
    for (s0, e0), (s1, e1) in zip(blocks[:-1], blocks[1:]):
        touched[s0:e0, s1:e1] = True
    assert not counts[~touched].any()
    assert counts.sum() == pytest.approx(5.0, rel=EXACT)  # one unit of mass per transition


def test_expected_transition_counts_need_a_sum_product_smoothing():
    with pytest.raises(ValueError, match="sum-product"):
        expected_transition_counts(forward(**small_problem(), semiring=MAX))


def test_viterbi_without_rng_takes_the_lowest_index_among_ties():
    path, _ = viterbi(**uniform_problem())
    assert path.tolist() == [0] * 8


def test_viterbi_tie_breaking_is_reproducible_for_a_seed():
    first = viterbi(**uniform_problem(), rng=np.random.default_rng(7)).path
    again = viterbi(**uniform_problem(), rng=np.random.default_rng(7)).path
    as_int = viterbi(**uniform_problem(), rng=7).path
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, as_int)


def test_viterbi_tie_breaking_depends_on_the_seed():
    paths = {tuple(viterbi(**uniform_problem(), rng=seed).path) for seed in range(5)}
    assert len(paths) > 1


def test_viterbi_leaves_the_global_random_state_alone():
    np.random.seed(0)
    before = np.random.get_state()[1].copy()
    viterbi(**uniform_problem(), rng=3)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


def test_viterbi_breaks_ties_only_among_exact_maxima():
    problem = uniform_problem(num_steps=3, num_states=3)
    problem["likelihoods"] = np.array([[1.0, 1.0, 0.5], [1.0, 1.0, 1.0], [0.5, 1.0, 1.0]])
    for seed in range(10):
        path = viterbi(**problem, rng=seed).path
        assert path[0] != 2 and path[2] != 0


def test_impossible_step_error_names_the_step():
    problem = small_problem()
    problem["likelihoods"][3] = 0.0
    with pytest.raises(ValueError, match=r"step t=3 is impossible"):
        forward(**problem)


def test_unreachable_block_error_names_the_step():
    problem = dict(small_problem(num_states=4, num_actions=1), likelihoods=None)
    problem["transitions"] = np.array([[[0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [0, 0, 0.5, 0.5], [0, 0, 0.5, 0.5]]])
    blocks = np.array([[0, 2], [0, 2], [2, 4], [2, 4], [2, 4], [2, 4]])
    with pytest.raises(ValueError, match=r"step t=2 is impossible"):
        viterbi(**problem, blocks=blocks)


INVALID_INPUTS = [
    ("transitions not 3-D", dict(transitions=np.ones((3, 4))), ValueError, r"transitions must have shape \(n_actions, N, N\)"),
    ("transitions not square", dict(transitions=np.ones((3, 4, 5)) / 5), ValueError, r"transitions must have shape"),
    ("transition rows not normalised", dict(transitions=np.full((3, 4, 4), 0.3)), ValueError, r"transitions\[0, 0, :\] sums to 1.2"),
    ("transitions NaN", dict(transitions=np.full((3, 4, 4), np.nan)), ValueError, r"transitions contains NaN"),
    ("transitions negative", dict(transitions=np.tile([-0.25, 0.75, 0.25, 0.25], (3, 4, 1))), ValueError,
     r"transitions must be non-negative"),
    ("transitions not numbers", dict(transitions=np.full((3, 4, 4), "x")), TypeError, r"transitions must hold real numbers"),
    ("action too large", dict(actions=np.array([0, 1, 3, 0, 1, 2])), ValueError, r"actions\[2\] = 3 is out of range"),
    ("action negative", dict(actions=np.array([0, -1, 0, 0, 1, 2])), ValueError, r"actions\[1\] = -1 is out of range"),
    ("actions not integers", dict(actions=np.array([0.0, 1, 2, 0, 1, 2])), TypeError, r"actions must hold integers"),
    ("actions 2-D", dict(actions=np.zeros((6, 1), dtype=int)), ValueError, r"actions must be a non-empty 1-D array"),
    ("actions empty", dict(actions=np.zeros(0, dtype=int)), ValueError, r"actions must be a non-empty 1-D array"),
    ("initial wrong size", dict(initial=np.full(3, 1 / 3)), ValueError, r"initial must have shape \(4,\)"),
    ("initial not normalised", dict(initial=np.full(4, 0.3)), ValueError, r"initial must sum to 1"),
    ("initial infinite", dict(initial=np.array([0.5, 0.5, np.inf, 0.0])), ValueError, r"initial must be finite"),
    ("likelihoods too few steps", dict(likelihoods=np.ones((5, 4))), ValueError, r"likelihoods must have shape \(T, N\) = \(6, 4\)"),
    ("likelihoods too few states", dict(likelihoods=np.ones((6, 3))), ValueError, r"likelihoods must have shape"),
    ("likelihoods negative", dict(likelihoods=np.full((6, 4), -1.0)), ValueError, r"likelihoods must be non-negative"),
    ("likelihoods NaN", dict(likelihoods=np.full((6, 4), np.nan)), ValueError, r"likelihoods contains NaN"),
    ("blocks too few steps", dict(blocks=np.array([[0, 2]] * 5)), ValueError, r"blocks must have shape \(T, 2\) = \(6, 2\)"),
    ("block past the last state", dict(blocks=np.array([[0, 2]] * 5 + [[2, 5]])), ValueError,
     r"blocks\[5\] = \[2, 5\) must be a non-empty range of states within \[0, 4\)"),
    ("block start negative", dict(blocks=np.array([[0, 2]] * 5 + [[-1, 2]])), ValueError, r"blocks\[5\] = \[-1, 2\)"),
    ("block empty", dict(blocks=np.array([[1, 1]] + [[0, 2]] * 5)), ValueError, r"blocks\[0\] = \[1, 1\) must be a non-empty"),
    ("blocks not integers", dict(blocks=np.array([[0.0, 2.0]] * 6)), TypeError, r"blocks must hold integers"),
    ("unknown semiring", dict(semiring="product"), ValueError, r"semiring must be one of"),
]


@pytest.mark.parametrize(
    "changes, error, message", [pytest.param(*case[1:], id=case[0]) for case in INVALID_INPUTS]
)
def test_invalid_input_is_refused_with_a_clear_error(changes, error, message):
    with pytest.raises(error, match=message):
        forward(**dict(small_problem(), **changes))


def test_invalid_rng_is_refused():
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator"):
        viterbi(**small_problem(), rng=np.random.RandomState(0))


def test_backward_refuses_log_normalisers_of_another_length():
    problem = small_problem()
    del problem["initial"]
    with pytest.raises(ValueError, match=r"log_normalisers must have shape \(6,\)"):
        backward(**problem, log_normalisers=np.zeros(5))


def test_pairwise_marginals_refuse_anything_but_a_forward_pass_or_smoothing():
    with pytest.raises(TypeError, match=r"expected the result of forward\(\) or smooth\(\)"):
        pairwise_marginals(small_problem())
