"""The CSCG's sparse storage against the dense path: what reads the counts gives what dense ``(A, N, N)`` arrays give.

The dense side is written out here in plain NumPy (forward-backward, Viterbi, ancestral sampling,
emission re-learning, the planner's graph) over ``CSCG.dense_counts()``; the model computes on its blocks.
Tolerances of 1e-12 are float64 rounding of sums taken in another order; equalities are exact where the
two sides do the same arithmetic (sampling, the planner's graph).
"""

import numpy as np
import pytest

from aifgraph.factorgraph import chain
from aifgraph.models.cscg import CSCG, CSCGGraph, learning, planning

N_CLONES = np.array([3, 2, 4])
N_ACTIONS = 2


def walk(seed: int, length: int = 60, n_observations: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.integers(n_observations, size=length), rng.integers(N_ACTIONS, size=length)


def dense_transitions(counts: np.ndarray, pseudocount: float) -> np.ndarray:
    values = counts + pseudocount
    totals = values.sum(axis=2, keepdims=True)
    return values / np.where(totals > 0, totals, 1.0)


def dense_forward_backward(T: np.ndarray, masks: np.ndarray, a: np.ndarray):
    """``(alpha, beta, log normalisers)`` with evidence ``masks[t]`` (``(T, N)``) from the uniform start."""
    steps, n = masks.shape
    alpha, beta, logs = np.zeros((steps, n)), np.ones((steps, n)), np.zeros(steps)
    message = masks[0] / n
    for t in range(steps):
        if t:
            message = (alpha[t - 1] @ T[a[t - 1]]) * masks[t]
        logs[t] = np.log(message.sum())
        alpha[t] = message / message.sum()
    for t in range(steps - 2, -1, -1):
        beta[t] = T[a[t]] @ (masks[t + 1] * beta[t + 1]) / np.exp(logs[t + 1])
    return alpha, beta, logs


def dense_em_counts(T: np.ndarray, masks: np.ndarray, a: np.ndarray) -> np.ndarray:
    alpha, beta, logs = dense_forward_backward(T, masks, a)
    counts = np.zeros_like(T)
    for t in range(masks.shape[0] - 1):
        xi = alpha[t][:, None] * T[a[t]] * (masks[t + 1] * beta[t + 1])[None, :]
        counts[a[t]] += xi / xi.sum()
    return counts


def clone_masks(model: CSCG, x: np.ndarray) -> np.ndarray:
    return (model.observation_of(np.arange(model.n_states))[None, :] == x[:, None]).astype(float)


def test_the_default_constructor_stores_no_counts_until_it_is_given_a_sequence():
    model = CSCG(np.full(1000, 50), 4)  # N = 50,000: dense counts would be 4 * 50,000^2 numbers
    assert model.counts.values.size == 0 and model.block_pairs == []


@pytest.mark.parametrize("seed", range(3))
def test_the_default_constructor_starts_from_random_counts_in_the_blocks_of_the_first_sequence(seed):
    x, a = walk(seed)
    lazy = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.01, rng=np.random.default_rng(seed))
    eager = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.01, rng=np.random.default_rng(seed), init_x=x)
    assert lazy.learn_em(x, a, n_iter=4, early_stop=False) == eager.learn_em(x, a, n_iter=4, early_stop=False)
    np.testing.assert_array_equal(lazy.dense_counts(), eager.dense_counts())
    assert lazy.block_pairs == [tuple(p) for p in learning.used_pairs(x, 3).tolist()]


def test_dense_init_draws_the_reference_random_counts_in_every_block():
    model = CSCG(N_CLONES, N_ACTIONS, rng=np.random.default_rng(4), dense_init=True)
    np.testing.assert_array_equal(model.dense_counts(), np.random.default_rng(4).random((N_ACTIONS, 9, 9)))


@pytest.mark.parametrize("pseudocount", [0.0, 0.05])
@pytest.mark.parametrize("seed", range(3))
def test_em_on_the_blocks_equals_dense_em(seed, pseudocount):
    x, a = walk(seed)
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=pseudocount, rng=np.random.default_rng(seed))
    model.bits_per_step(x, a)  # draws the initial counts
    counts, masks = model.dense_counts(), clone_masks(model, x)
    history = model.learn_em(x, a, n_iter=3, early_stop=False)
    for before in history:
        T = dense_transitions(counts, pseudocount)
        assert before == pytest.approx(-dense_forward_backward(T, masks, a)[2].mean() / np.log(2), abs=1e-12)
        counts = dense_em_counts(T, masks, a)
    np.testing.assert_allclose(model.dense_counts(), counts, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_decode_on_the_blocks_equals_dense_viterbi(seed):
    x, a = walk(seed)
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.01, rng=np.random.default_rng(seed))
    model.learn_em(x, a, n_iter=2)
    T, masks = dense_transitions(model.dense_counts(), 0.01), clone_masks(model, x)
    n = model.n_states
    scores, back = masks[0] / n, []
    for t in range(1, x.size):
        candidates = scores[:, None] * T[a[t - 1]] * masks[t][None, :]
        back.append(candidates.argmax(axis=0))
        scores = candidates.max(axis=0)
        scores /= scores.max()
    path = [int(scores.argmax())]
    for pointers in reversed(back):
        path.append(int(pointers[path[-1]]))
    np.testing.assert_array_equal(model.decode(x, a), path[::-1])


@pytest.mark.parametrize("pseudocount", [0.0, 0.3])
def test_sampling_on_the_blocks_draws_what_the_dense_rows_draw(pseudocount):
    x, a = walk(5)
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=pseudocount, rng=np.random.default_rng(5))
    model.learn_em(x, a, n_iter=2)
    T = model.dense_transitions()
    clone_obs = model.observation_of(np.arange(model.n_states))
    model.rng = np.random.default_rng(11)
    sampled = model.sample(200)
    rng = np.random.default_rng(11)
    actions = rng.integers(N_ACTIONS, size=200)
    state, expected = int(rng.integers(model.n_states)), []
    for t in range(200):
        expected.append(clone_obs[state])
        if t + 1 < 200:
            row = T[actions[t], state]
            state = int(rng.choice(model.n_states, p=row / row.sum()))
    np.testing.assert_array_equal(sampled[0], expected)
    np.testing.assert_array_equal(sampled[1], actions)


@pytest.mark.parametrize("pseudocount", [0.0, 0.3])
def test_the_sparse_transition_matrices_plus_the_leak_are_the_dense_transitions(pseudocount):
    x, a = walk(6)
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=pseudocount, rng=np.random.default_rng(6))
    model.learn_em(x, a, n_iter=2)
    matrices, leak = model.transition_matrices()
    joined = np.stack([m.toarray() for m in matrices]) + leak[:, :, None]
    if pseudocount == 0:
        np.testing.assert_array_equal(joined, model.dense_transitions())  # the same arithmetic
    else:
        np.testing.assert_allclose(joined, model.dense_transitions(), rtol=0, atol=1e-15)  # c/t + p/t vs (c+p)/t


def test_the_sparse_transitions_store_only_the_counted_entries():
    x, a = walk(7)
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.0, rng=np.random.default_rng(7))
    model.learn_viterbi(x, a, n_iter=3)
    matrices, _ = model.transition_matrices()
    assert sum(m.nnz for m in matrices) == np.count_nonzero(model.dense_counts())


@pytest.mark.parametrize("training", ["viterbi", "em"])
@pytest.mark.parametrize("seed", range(4))
def test_bridge_on_the_sparse_graph_equals_bridge_on_the_dense_graph(seed, training):
    _, a = walk(seed, length=200)
    x = np.arange(200) % 3  # 0 -> 1 -> 2 -> 0: from a clone of 0, a clone of 2 is two moves away
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.0, rng=np.random.default_rng(seed))
    if training == "viterbi":
        model.learn_viterbi(x, a, n_iter=3)  # hard counts: many exact ties, broken by the generator
    else:
        model.learn_em(x, a, n_iter=3)  # soft counts: the best target depends on the maximum over paths
    dense = CSCGGraph(lambda free: model.dense_transitions(0.0).astype(np.float64), model.n_states, N_ACTIONS)
    belief = np.random.default_rng(seed).random(model.n_states) * (model.observation_of(np.arange(9)) == 0)
    targets = np.arange(model.offsets[2], model.offsets[3])  # not believed: the path has at least one move
    paths = [planning.bridge(graph, belief, targets, 20, np.random.default_rng(seed)) for graph in (model.graph(), dense)]
    assert paths[0] is not None and paths[1] is not None and paths[0].actions.size == 2
    if paths[0] is not None:
        np.testing.assert_array_equal(paths[0].actions, paths[1].actions)
        np.testing.assert_array_equal(paths[0].states, paths[1].states)


def test_the_planner_view_without_pseudocount_is_sparse():
    model = CSCG(np.full(1000, 50), 4)
    graph = model.graph().transition_graph(True)
    assert len(graph) == 4 and all(m.shape == (50_000, 50_000) and m.nnz == 0 for m in graph)


@pytest.mark.parametrize("seed", range(3))
def test_emission_relearning_on_the_sparse_transitions_equals_the_dense_smoother(seed):
    x, a = walk(seed, length=80)
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.02, rng=np.random.default_rng(seed))
    model.learn_em(x, a, n_iter=3)
    history, E = model.learn_emissions(x, a, n_iter=4)
    T, n = model.dense_transitions().astype(np.float64), model.n_states
    dense_E = learning.emission_matrix(np.ones((n, 3)) + 1e-20, 0.02)
    dense_history = []
    for _ in range(len(history)):
        smoothed = chain.smooth(T, a, np.full(n, 1.0 / n), likelihoods=dense_E[:, x].T)
        counts = np.zeros((n, 3))
        np.add.at(counts.T, x, smoothed.marginals.dense())
        dense_E = learning.emission_matrix(counts + 1e-20, 0.02)
        dense_history.append(float(learning.bits(smoothed.forward.log_normalisers).mean()))
    np.testing.assert_allclose(history, dense_history, rtol=0, atol=1e-12)
    np.testing.assert_allclose(E, dense_E, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(dense_init=1), TypeError, "dense_init must be a bool"),
        (dict(dense_init=True, init_x=[0, 1]), ValueError, "at most one of init_counts, init_x and dense_init"),
        (dict(dense_init=True, init_counts=np.ones((2, 9, 9))), ValueError, "init_counts and dense_init"),
    ],
)
def test_bad_initialisation_raises_naming_the_arguments(kwargs, error, message):
    with pytest.raises(error, match=message):
        CSCG(N_CLONES, N_ACTIONS, **kwargs)
