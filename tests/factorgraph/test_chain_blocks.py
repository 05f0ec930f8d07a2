"""Transitions given as blocks (:class:`TransitionBlocks` with ``groups``) against the same transitions dense.

Each problem is a random partition of the states into groups, a random subset of group pairs stored (the
rest zero), random transitions in the stored blocks (each row normalised over its stored blocks, so the
dense array is a valid input too) and a walk over the groups that only takes stored pairs. The dense side
is the same chain with ``blocks`` set to each step's group: everything must agree to float64 rounding
(1e-12: both sides multiply and add the same numbers, possibly in another order).
"""

from __future__ import annotations

import numpy as np
import pytest

from aifgraph.factorgraph.chain import expected_transition_counts, forward, pairwise_marginals, smooth, viterbi
from aifgraph.factorgraph.semiring import MAX, SUM
from aifgraph.factorgraph.transition_blocks import TransitionBlocks

EXACT = 1e-12


def sparse_problem(seed: int, num_steps: int = 30, dtype=np.float64):
    """``(blocks transitions, dense transitions, actions, initial, groups)``."""
    rng = np.random.default_rng(seed)
    num_groups = int(rng.integers(2, 6))
    num_actions = int(rng.integers(1, 4))
    sizes = rng.integers(1, 7, num_groups)
    offsets = np.concatenate(([0], np.cumsum(sizes)))
    n = int(offsets[-1])
    stored = rng.random((num_groups, num_groups)) < 0.5
    stored[np.arange(num_groups), rng.integers(num_groups, size=num_groups)] = True  # every group has a successor
    mask = np.zeros((n, n), dtype=bool)
    for g, h in zip(*np.nonzero(stored)):
        mask[offsets[g]:offsets[g + 1], offsets[h]:offsets[h + 1]] = True
    dense = rng.random((num_actions, n, n)) * mask * (rng.random((num_actions, n, n)) > 0.2)
    dense[:, mask.any(axis=1)] += 1e-3 * mask[mask.any(axis=1)]  # no empty row inside a stored block
    dense /= dense.sum(axis=2, keepdims=True)
    groups = np.empty(num_steps, dtype=np.int64)
    groups[0] = rng.integers(num_groups)
    for t in range(1, num_steps):
        groups[t] = rng.choice(np.flatnonzero(stored[groups[t - 1]]))
    blocks = TransitionBlocks.from_dense(dense, offsets, dtype=dtype)
    initial = rng.random(n) + 0.1
    actions = rng.integers(num_actions, size=num_steps)
    return blocks, dense.astype(dtype), actions, initial / initial.sum(), groups


def dense_inputs(problem):
    blocks, dense, actions, initial, groups = problem
    offsets = blocks.group_offsets
    return dict(transitions=dense, actions=actions, initial=initial,
                blocks=np.stack((offsets[groups], offsets[groups + 1]), axis=1))


def block_inputs(problem):
    blocks, _, actions, initial, groups = problem
    return dict(transitions=blocks, actions=actions, initial=initial, groups=groups)


SEEDS = range(12)


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=lambda s: s.name)
@pytest.mark.parametrize("seed", SEEDS)
def test_block_forward_equals_dense_forward(seed, semiring):
    problem = sparse_problem(seed)
    ours = forward(**block_inputs(problem), semiring=semiring)
    dense = forward(**dense_inputs(problem), semiring=semiring)
    np.testing.assert_allclose(ours.messages.values, dense.messages.values, rtol=EXACT, atol=EXACT)
    np.testing.assert_allclose(ours.log_normalisers, dense.log_normalisers, rtol=EXACT)


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=lambda s: s.name)
@pytest.mark.parametrize("seed", SEEDS)
def test_block_smoothing_equals_dense_smoothing(seed, semiring):
    problem = sparse_problem(seed)
    ours = smooth(**block_inputs(problem), semiring=semiring)
    dense = smooth(**dense_inputs(problem), semiring=semiring)
    np.testing.assert_allclose(ours.marginals.values, dense.marginals.values, rtol=EXACT, atol=EXACT)
    np.testing.assert_allclose(pairwise_marginals(ours), pairwise_marginals(dense), rtol=EXACT, atol=EXACT)


@pytest.mark.parametrize("seed", SEEDS)
def test_block_counts_equal_dense_counts_and_stay_in_the_stored_blocks(seed):
    problem = sparse_problem(seed)
    ours = expected_transition_counts(forward(**block_inputs(problem)))
    dense = expected_transition_counts(forward(**dense_inputs(problem)))
    assert isinstance(ours, TransitionBlocks)
    np.testing.assert_array_equal(ours.pairs, problem[0].pairs)
    np.testing.assert_allclose(ours.dense(), dense, rtol=EXACT, atol=EXACT)
    assert ours.values.sum() == pytest.approx(problem[2].size - 1, rel=EXACT)


@pytest.mark.parametrize("seed", SEEDS)
def test_block_viterbi_equals_dense_viterbi_with_the_same_seed(seed):
    problem = sparse_problem(seed)
    ours = viterbi(**block_inputs(problem), rng=seed)
    dense = viterbi(**dense_inputs(problem), rng=seed)
    np.testing.assert_array_equal(ours.path, dense.path)
    assert ours.log_max == pytest.approx(dense.log_max, rel=EXACT)


@pytest.mark.parametrize("seed", range(4))
def test_float32_blocks_agree_with_float64_to_single_precision(seed):
    # float32 rounding: ~6e-8 per operation; 30 normalised steps of a few products each stay below 1e-5.
    single = forward(**block_inputs(sparse_problem(seed, dtype=np.float32)))
    double = forward(**block_inputs(sparse_problem(seed)))
    assert single.messages.values.dtype == np.float32
    np.testing.assert_allclose(single.log_normalisers, double.log_normalisers, rtol=1e-5, atol=1e-6)
    counts = expected_transition_counts(single)
    assert counts.values.dtype == np.float32
    np.testing.assert_allclose(counts.values, expected_transition_counts(double).values, atol=1e-5)


def test_a_step_between_groups_without_a_stored_block_names_the_step():
    blocks, _, actions, initial, groups = sparse_problem(0)
    unstored = [h for h in range(blocks.num_groups) if blocks.index(groups[4], h) < 0]
    assert unstored, "the problem of seed 0 has a group pair that is not stored"
    groups = groups.copy()
    groups[5] = unstored[0]
    with pytest.raises(ValueError, match=rf"step t=5 is impossible: the transitions hold no block from group "
                                         rf"{groups[4]} \(step 4\) to group {groups[5]}"):
        forward(blocks, actions, initial, groups=groups)


def test_dense_view_of_blocks_is_zero_outside_the_stored_pairs():
    blocks, dense, *_ = sparse_problem(1)
    np.testing.assert_array_equal(blocks.dense(), dense)


BAD_BLOCKS = [
    ("pairs unsorted", dict(pairs=np.array([[1, 0], [0, 1]])), ValueError, "pairs must be distinct and sorted"),
    ("pair out of range", dict(pairs=np.array([[0, 2]])), ValueError, r"pairs must hold group indices in \[0, 2\)"),
    ("values of the wrong size", dict(values=np.zeros(3)), ValueError, "values must be flat with 8 entries"),
    ("values not floats", dict(values=np.zeros(8, dtype=np.int64)), TypeError, "values must be float64 or float32"),
    ("empty group", dict(group_offsets=np.array([0, 2, 2])), ValueError, "every group non-empty"),
    ("no actions", dict(num_actions=0), ValueError, "num_actions must be an int >= 1"),
]


@pytest.mark.parametrize("changes, error, message", [pytest.param(*c[1:], id=c[0]) for c in BAD_BLOCKS])
def test_bad_blocks_are_refused_naming_the_argument(changes, error, message):
    arguments = dict(group_offsets=np.array([0, 2, 4]), pairs=np.array([[0, 1]]), values=np.full(8, 0.5),
                     num_actions=2)
    with pytest.raises(error, match=message):
        TransitionBlocks(**dict(arguments, **changes))


def test_rows_summing_above_one_over_the_stored_blocks_are_refused():
    blocks = TransitionBlocks(np.array([0, 2, 4]), np.array([[0, 0], [0, 1]]), np.full(8, 0.5), 1)
    with pytest.raises(ValueError, match=r"row \(action 0, state 0\) sum to 2"):
        forward(blocks, np.zeros(3, dtype=int), np.full(4, 0.25), groups=np.array([0, 1, 0]))


def test_groups_and_blocks_go_with_their_own_kind_of_transitions():
    blocks, dense, actions, initial, groups = sparse_problem(2)
    with pytest.raises(ValueError, match="TransitionBlocks need groups"):
        forward(blocks, actions, initial)
    with pytest.raises(ValueError, match="groups go with TransitionBlocks"):
        forward(dense, actions, initial, groups=groups)
    with pytest.raises(ValueError, match=r"groups\[0\] = 99 is not a group"):
        forward(blocks, actions, initial, groups=np.concatenate(([99], groups[1:])))


# ---------------------------------------------------------------- checkpointed forward passes, float32 sums
# A forward pass with checkpoint_every=k keeps every k-th message; the counts and pairwise marginals computed
# from it (the other messages computed again, one segment of k steps at a time) equal those of the full pass.

EVERY = [2, 3, 7, 29, 30, 31, 100]
TOLERANCE = {np.float64: EXACT, np.float32: 1e-6}


def _values(counts):
    return counts.values if isinstance(counts, TransitionBlocks) else counts


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=lambda d: d.__name__)
@pytest.mark.parametrize("inputs", [block_inputs, dense_inputs], ids=["blocks", "dense"])
@pytest.mark.parametrize("every", EVERY)
@pytest.mark.parametrize("seed", range(4))
def test_counts_from_checkpoints_equal_counts_from_every_message(seed, every, inputs, dtype):
    problem = sparse_problem(seed, dtype=dtype)
    full = forward(**inputs(problem))
    kept = forward(**inputs(problem), checkpoint_every=every)
    np.testing.assert_allclose(kept.log_normalisers, full.log_normalisers, rtol=TOLERANCE[dtype])
    np.testing.assert_allclose(kept.checkpoints.values,
                               np.concatenate([full.messages.at(t) for t in range(0, 30, every)]),
                               rtol=TOLERANCE[dtype], atol=TOLERANCE[dtype])
    np.testing.assert_allclose(_values(expected_transition_counts(kept)), _values(expected_transition_counts(full)),
                               rtol=TOLERANCE[dtype], atol=TOLERANCE[dtype])


@pytest.mark.parametrize("semiring", [SUM, MAX], ids=lambda s: s.name)
@pytest.mark.parametrize("every", [2, 5, 30])
@pytest.mark.parametrize("seed", range(4))
def test_pairwise_marginals_from_checkpoints_equal_those_from_every_message(seed, every, semiring):
    problem = sparse_problem(seed)
    full = forward(**block_inputs(problem), semiring=semiring)
    kept = forward(**block_inputs(problem), semiring=semiring, checkpoint_every=every)
    np.testing.assert_allclose(pairwise_marginals(kept), pairwise_marginals(full), rtol=EXACT, atol=EXACT)


def test_a_checkpointed_pass_refuses_to_hand_out_every_message():
    kept = forward(**block_inputs(sparse_problem(0)), checkpoint_every=4)
    assert kept.checkpoint_every == 4 and kept.checkpoints.num_steps == 8  # steps 0, 4, ..., 28
    with pytest.raises(ValueError, match="every 4th step only"):
        kept.messages


@pytest.mark.parametrize("every, error", [(0, ValueError), (-3, ValueError), (2.0, TypeError), (True, TypeError)])
def test_bad_checkpoint_every_is_refused(every, error):
    with pytest.raises(error, match="checkpoint_every"):
        forward(**block_inputs(sparse_problem(0)), checkpoint_every=every)


def test_float32_log_likelihood_keeps_the_small_terms_of_a_nearly_deterministic_chain():
    """Each state moves to one successor (probability ~1) and leaks ~1e-3 to all others: every step's
    message then sums one large term and many tiny ones, which a float32 sum drops, always in the same
    direction (the float32 pass was off by 8e-11 per step here, 8e-5 of the per-step log-likelihood, when it summed
    in float32, and by 4e-13 when it took the previous message to sum to exactly 1; now ~2e-17).
    Both precisions read the same float32 tables (rows summing to a little under 1, as blocks allow)."""
    rng = np.random.default_rng(0)
    n, num_steps, num_actions = 64, 5000, 2
    table = 1e-3 * rng.random((num_actions, n, n))
    table[:, np.arange(n), rng.permutation(n)] += 1.0
    table = (table / table.sum(axis=2, keepdims=True) * (1 - 1e-6)).astype(np.float32)
    actions = rng.integers(num_actions, size=num_steps)
    groups = np.zeros(num_steps, dtype=np.int64)
    log_likelihood = {}
    for dtype in (np.float64, np.float32):
        blocks = TransitionBlocks(np.array([0, n]), np.array([[0, 0]]), table.astype(dtype).ravel(), num_actions)
        log_likelihood[dtype] = forward(blocks, actions, np.full(n, 1.0 / n, dtype=dtype), groups=groups).log_likelihood
    assert abs(log_likelihood[np.float32] - log_likelihood[np.float64]) / num_steps < 1e-14
