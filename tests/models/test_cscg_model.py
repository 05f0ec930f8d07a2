"""The CSCG model: layout, storage by blocks, growth, learning invariants, planning, sampling, bad input."""

import numpy as np
import pytest

from aifgraph.models.cscg import CSCG

N_CLONES = np.array([3, 2, 4])
N_ACTIONS = 2


def model(seed: int = 0, pseudocount: float = 0.01, n_clones=N_CLONES) -> CSCG:
    return CSCG(n_clones, N_ACTIONS, pseudocount=pseudocount, rng=np.random.default_rng(seed))


def sequence(seed: int = 0, length: int = 40) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1000 + seed)
    return rng.integers(len(N_CLONES), size=length), rng.integers(N_ACTIONS, size=length)


def test_transitions_are_the_normalised_counts_plus_pseudocount():
    counts = np.random.default_rng(0).random((N_ACTIONS, 9, 9))
    m = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.5, init_counts=counts)
    expected = (counts + 0.5) / (counts + 0.5).sum(axis=2, keepdims=True)
    np.testing.assert_allclose(m.dense_transitions(), expected, rtol=1e-14)
    np.testing.assert_allclose(m.transition_tensor(), expected.transpose(2, 1, 0), rtol=1e-14)


def test_clones_are_laid_out_contiguously_per_observation():
    m = model()
    np.testing.assert_array_equal(m.offsets, [0, 3, 5, 9])
    np.testing.assert_array_equal(m.observation_of(np.arange(9)), [0, 0, 0, 1, 1, 2, 2, 2, 2])


def test_after_learning_only_the_blocks_the_data_uses_are_stored():
    m = model()
    x = np.array([0, 0, 1, 0, 0, 1])
    m.learn_em(x, np.zeros(6, dtype=int), n_iter=2)
    assert m.block_pairs == [(0, 0), (0, 1), (1, 0)]
    assert m.block(2, 2) is None


def test_each_step_deposits_one_unit_of_count_mass_in_its_own_block():
    m = model()
    x, a = sequence()
    counts = m.expected_counts(x, a)
    offsets = m.offsets
    for action in range(N_ACTIONS):
        for i in range(len(N_CLONES)):
            for j in range(len(N_CLONES)):
                steps = np.sum((a[:-1] == action) & (x[:-1] == i) & (x[1:] == j))
                block = counts[action, offsets[i] : offsets[i + 1], offsets[j] : offsets[j + 1]]
                assert block.sum() == pytest.approx(steps, abs=1e-10)
    assert counts.sum() == pytest.approx(len(x) - 1, rel=1e-12)


def test_em_never_decreases_the_likelihood():
    m = model(pseudocount=1e-3)
    x, a = sequence(length=200)
    history = m.learn_em(x, a, n_iter=30, early_stop=False)
    # EM's guarantee is exact; 1e-12 allows float64 round-off in a sum over 200 steps
    assert np.all(np.diff(history) <= 1e-12)
    assert history[-1] < history[0]


def test_em_history_reports_the_model_before_each_update():
    m = model()
    x, a = sequence()
    before = m.bits_per_step(x, a)
    history = m.learn_em(x, a, n_iter=2, early_stop=False)
    assert history[0] == pytest.approx(before, rel=1e-12)


def test_em_stops_after_the_first_iteration_that_does_not_improve():
    m = CSCG(np.array([1, 1]), 1, pseudocount=0.0, init_counts=np.ones((1, 2, 2)))
    # one clone per observation: the first update reaches the maximum, the second cannot improve on it
    history = m.learn_em(np.array([0, 1, 1, 0, 1]), np.zeros(5, dtype=int), n_iter=50)
    assert len(history) == 3
    assert history[2] == pytest.approx(history[1], rel=1e-12)


def test_viterbi_training_counts_the_decoded_path():
    m = model(pseudocount=1e-3)
    x, a = sequence()
    m.learn_em(x, a, n_iter=5)
    path = m.decode(x, a)
    m.learn_viterbi(x, a, n_iter=1)
    expected = np.zeros((N_ACTIONS, 9, 9))
    np.add.at(expected, (a[:-1], path[:-1], path[1:]), 1.0)
    np.testing.assert_array_equal(m.dense_counts(), expected)


def test_viterbi_training_never_decreases_the_best_path_likelihood():
    m = model(pseudocount=1e-3)
    x, a = sequence(length=200)
    history = m.learn_viterbi(x, a, n_iter=10, early_stop=False)
    assert np.all(np.diff(history) <= 1e-12)


def test_growing_clones_with_zero_mass_changes_only_the_uniform_start():
    m = model(pseudocount=0.0)
    x, a = sequence()
    x[0] = 0
    before = m.step_bits(x, a)
    m.add_clones(2, 3)
    after = m.step_bits(x, a)
    np.testing.assert_allclose(after[1:], before[1:], rtol=1e-12)
    assert after[0] == pytest.approx(-np.log2(N_CLONES[0] / 12))


def test_growing_observations_and_actions_with_zero_mass_keeps_the_counts():
    m = model()
    counts = m.dense_counts()
    m.add_observations([2])
    m.add_actions(1)
    grown = m.dense_counts()
    assert grown.shape == (N_ACTIONS + 1, 11, 11)
    np.testing.assert_array_equal(grown[:N_ACTIONS, :9, :9], counts)
    assert grown[N_ACTIONS:].sum() == 0 and grown[:, 9:].sum() == 0 and grown[:, :, 9:].sum() == 0


def test_growing_clones_inside_the_layout_shifts_later_clones():
    m = model()
    counts = m.dense_counts()
    m.add_clones(0, 2)
    grown = m.dense_counts()
    keep = np.r_[0:3, 5:11]  # old clones 0..8 after two new clones of observation 0
    np.testing.assert_array_equal(grown[:, keep][:, :, keep], counts)


def test_seeded_runs_are_identical():
    x, a = sequence(length=100)
    runs = []
    for _ in range(2):
        m = model(seed=5)
        runs.append((m.learn_em(x, a, n_iter=5), m.learn_viterbi(x, a, n_iter=3), m.decode(x, a)))
    assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
    np.testing.assert_array_equal(runs[0][2], runs[1][2])


def test_emission_relearning_never_decreases_the_likelihood_and_gives_distributions():
    m = model(pseudocount=1e-3)
    x, a = sequence(length=100)
    m.learn_em(x, a, n_iter=10)
    history, E = m.learn_emissions(x, a, n_iter=10)
    assert np.all(np.diff(history[:-1]) <= 1e-12)
    assert E.shape == (9, 3)
    np.testing.assert_allclose(E.sum(axis=1), 1.0)


def line_graph() -> CSCG:
    """Three observations with one clone each; action 0 moves 0 -> 1 -> 2, action 1 stays."""
    counts = np.zeros((2, 3, 3))
    counts[0, 0, 1] = counts[0, 1, 2] = counts[0, 2, 2] = 1.0
    counts[1] = np.eye(3)
    return CSCG(np.ones(3, dtype=int), 2, pseudocount=1.0, init_counts=counts)


def test_bridge_finds_the_path_through_the_counts():
    plan = line_graph().bridge(np.array([1.0, 0.0, 0.0]), [2])
    np.testing.assert_array_equal(plan.actions, [0, 0])
    np.testing.assert_array_equal(plan.states, [0, 1, 2])


def test_bridge_ignores_pseudocount_mass():
    # with pseudocount 1 every transition has mass, but 2 -> 0 was never counted
    assert line_graph().bridge(np.array([0.0, 0.0, 1.0]), [0]) is None


def test_bridge_to_a_target_already_believed_is_empty():
    plan = line_graph().bridge(np.array([0.0, 1.0, 0.0]), [1, 2])
    assert plan.actions.size == 0 and plan.states.tolist() == [1]


def test_samples_are_possible_under_the_model_and_seeded():
    counts = np.zeros((2, 3, 3))
    counts[0, 0, 1] = counts[0, 1, 2] = counts[0, 2, 0] = 1.0
    counts[1] = np.eye(3)
    draws = [CSCG(np.ones(3, dtype=int), 2, init_counts=counts, rng=np.random.default_rng(3)).sample(30) for _ in range(2)]
    np.testing.assert_array_equal(draws[0][0], draws[1][0])
    x, a = draws[0]
    for t in range(29):
        expected = (x[t] + 1) % 3 if a[t] == 0 else x[t]
        assert x[t + 1] == expected


@pytest.mark.parametrize(
    "x, a, message",
    [
        ([0, 3, 1], [0, 0, 0], r"x\[1\] = 3 is outside the 3 observations"),
        ([0, -1, 1], [0, 0, 0], r"x\[1\] = -1 is outside"),
        ([0, 1, 1], [0, 2, 0], r"a\[1\] = 2 is outside the 2 actions"),
        ([0, 1, 1], [0, 0], "same length"),
        ([], [], "x is empty"),
        ([[0, 1]], [[0, 0]], "1-D"),
        ([0.0, 1.0], [0, 0], "integers"),
    ],
)
def test_bad_sequences_raise_a_clear_error(x, a, message):
    with pytest.raises(ValueError, match=message):
        model().bits_per_step(np.array(x), np.array(a))


def test_a_forward_pass_that_meets_an_impossible_transition_names_the_step():
    counts = np.zeros((1, 2, 2))
    counts[0, 0, 0] = counts[0, 1, 1] = 1.0  # observation 0 never leads to observation 1
    m = CSCG(np.array([1, 1]), 1, pseudocount=0.0, init_counts=counts)
    with pytest.raises(ValueError, match="step t=2"):
        m.bits_per_step(np.array([0, 0, 1]), np.zeros(3, dtype=int))


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(n_clones=[2, 0], n_actions=1), ValueError, "n_clones must be >= 1"),
        (dict(n_clones=[], n_actions=1), ValueError, "non-empty"),
        (dict(n_clones=[2], n_actions=0), ValueError, "n_actions must be >= 1"),
        (dict(n_clones=[2], n_actions=1, pseudocount=-1.0), ValueError, "pseudocount"),
        (dict(n_clones=[2], n_actions=1, init_counts=np.ones((1, 3, 3))), ValueError, r"expected \(n_actions, N, N\)"),
        (dict(n_clones=[2], n_actions=1, init_counts=-np.ones((1, 2, 2))), ValueError, "non-negative"),
        (dict(n_clones=[2], n_actions=1, rng=0), TypeError, "Generator"),
        (dict(n_clones=[2], n_actions=1, dtype=np.float16), TypeError, "dtype must be np.float64 or np.float32"),
        (dict(n_clones=[2], n_actions=1, init_counts=np.ones((1, 2, 2)), init_x=[0, 0]), ValueError,
         "at most one of init_counts, init_x"),
    ],
)
def test_bad_construction_raises_naming_the_argument(kwargs, error, message):
    with pytest.raises(error, match=message):
        CSCG(**kwargs)


def trained_on_pairs_01_and_10(pseudocount: float) -> CSCG:
    """A model whose counts hold only the observation pairs (0, 1) and (1, 0) (then 2 never follows 0)."""
    m = CSCG(N_CLONES, N_ACTIONS, pseudocount=pseudocount, rng=np.random.default_rng(0), init_x=[0, 1, 0])
    m.learn_em(np.array([0, 1, 0, 1, 0, 1]), np.zeros(6, dtype=int), n_iter=3)
    return m


def test_an_unseen_pair_without_pseudocount_is_an_error_naming_the_step():
    m = trained_on_pairs_01_and_10(pseudocount=0.0)
    assert m.block_pairs == [(0, 1), (1, 0)]
    with pytest.raises(ValueError, match=r"step t=3 is impossible: the transitions hold no block from group 0 "
                                         r"\(step 2\) to group 2"):
        m.bits_per_step(np.array([0, 1, 0, 2]), np.zeros(4, dtype=int))


def test_an_unseen_pair_with_a_pseudocount_is_possible_and_costs_its_share():
    m = trained_on_pairs_01_and_10(pseudocount=0.01)
    x, a = np.array([0, 1, 0, 2]), np.zeros(4, dtype=int)
    bits = m.step_bits(x, a)
    assert np.isfinite(bits).all()
    # the last step is reached by pseudocount mass only: p(x_3 = 2 | past) = belief_2 @ T[0][:, clones of 2]
    offsets = m.offsets
    share = m.filtered_belief(x[:3], a[:3]) @ m.dense_transitions()[0][:, offsets[2] : offsets[3]].sum(axis=1)
    assert bits[3] == pytest.approx(-np.log2(share), rel=1e-12)


def test_transition_blocks_are_the_dense_transitions_over_the_pairs_the_sequence_uses():
    m = model(pseudocount=0.1)
    x, _ = sequence()
    blocks = m.transition_blocks(x)
    dense = m.dense_transitions()
    offsets = m.offsets
    used = {(int(i), int(j)) for i, j in zip(x[:-1], x[1:])}
    assert [tuple(p) for p in blocks.pairs.tolist()] == sorted(used)
    for p, (i, j) in enumerate(blocks.pairs):
        expected = dense[:, offsets[i] : offsets[i + 1], offsets[j] : offsets[j + 1]]
        np.testing.assert_allclose(blocks.block(p), expected, rtol=1e-14)


def test_random_initial_counts_from_a_sequence_fill_only_its_blocks():
    x, a = sequence()
    m = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.01, rng=np.random.default_rng(0), init_x=x)
    assert m.block_pairs == sorted({(int(i), int(j)) for i, j in zip(x[:-1], x[1:])})
    assert (m.counts.values > 0).all() and (m.counts.values < 1).all()


def test_float32_learning_follows_float64_to_single_precision():
    # float32 rounding (~6e-8 per operation) over 5 EM iterations of a 200-step sequence stays below 1e-5.
    x, a = sequence(length=200)
    counts = np.random.default_rng(3).random((N_ACTIONS, 9, 9))
    histories = {}
    for dtype in (np.float32, np.float64):
        m = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.01, init_counts=counts, dtype=dtype)
        histories[dtype] = m.learn_em(x, a, n_iter=5, early_stop=False)
        assert m.counts.values.dtype == dtype
    np.testing.assert_allclose(histories[np.float32], histories[np.float64], rtol=1e-5)


@pytest.mark.parametrize("every", [2, 13, 500])
def test_em_with_checkpointed_forward_messages_learns_the_same_counts(every):
    # checkpoint_every only changes which forward messages are kept (the others are computed again)
    x, a = sequence(length=200)
    counts = np.random.default_rng(3).random((N_ACTIONS, 9, 9))
    models = {k: CSCG(N_CLONES, N_ACTIONS, pseudocount=0.01, init_counts=counts) for k in (1, every)}
    histories = {k: m.learn_em(x, a, n_iter=3, early_stop=False, checkpoint_every=k) for k, m in models.items()}
    np.testing.assert_allclose(histories[every], histories[1], rtol=1e-14)
    np.testing.assert_allclose(models[every].counts.values, models[1].counts.values, rtol=1e-12, atol=1e-14)


def test_bad_checkpoint_every_is_refused_before_the_counts_change():
    m = model(pseudocount=0.1)
    x, a = sequence()
    m.bits_per_step(x, a)  # the first sequence draws the initial counts
    before = m.counts.values.copy()
    with pytest.raises(ValueError, match="checkpoint_every must be >= 1"):
        m.em_step(x, a, checkpoint_every=0)
    np.testing.assert_array_equal(m.counts.values, before)
