"""The CSCG's inference against a brute-force dense HMM: every clone path enumerated, on short sequences.

The brute force knows nothing of blocks or of the chain kernel: it sums (or maximises) the joint
probability of every path of clones consistent with the observations. Tolerances are float64 round-off
over a handful of products.
"""

import itertools

import numpy as np
import pytest

from aifgraph.models.cscg import CSCG

N_CLONES = np.array([2, 1, 3])
N_ACTIONS = 2


def random_model(seed: int, pseudocount: float = 0.1) -> CSCG:
    rng = np.random.default_rng(seed)
    return CSCG(N_CLONES, N_ACTIONS, pseudocount=pseudocount, rng=rng, dense_init=True)


def random_sequence(seed: int, length: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(100 + seed)
    return rng.integers(len(N_CLONES), size=length), rng.integers(N_ACTIONS, size=length)


def path_probabilities(model: CSCG, x, a):
    """Every clone path consistent with ``x``, and its joint probability ``p(x, path | a)``."""
    T = model.dense_transitions()
    offsets = model.offsets
    ranges = [range(offsets[o], offsets[o + 1]) for o in x]
    paths, probabilities = [], []
    for path in itertools.product(*ranges):
        p = 1.0 / model.n_states
        for t in range(1, len(x)):
            p *= T[a[t - 1], path[t - 1], path[t]]
        paths.append(path)
        probabilities.append(p)
    return np.array(paths), np.array(probabilities)


@pytest.mark.parametrize("seed", range(4))
def test_log_likelihood_equals_the_sum_over_all_clone_paths(seed):
    model = random_model(seed)
    x, a = random_sequence(seed, 5)
    _, probabilities = path_probabilities(model, x, a)
    assert model.log_likelihood(x, a) == pytest.approx(np.log(probabilities.sum()), rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_bits_per_step_are_the_conditional_surprises(seed):
    model = random_model(seed)
    x, a = random_sequence(seed, 5)
    prefix = [np.log2(path_probabilities(model, x[: t + 1], a[: t + 1])[1].sum()) for t in range(5)]
    expected = -np.diff(np.r_[0.0, prefix])
    np.testing.assert_allclose(model.step_bits(x, a), expected, rtol=1e-10)
    assert model.bits_per_step(x, a) == pytest.approx(expected.mean(), rel=1e-10)


@pytest.mark.parametrize("seed", range(4))
def test_expected_counts_equal_the_posterior_pairwise_marginals(seed):
    model = random_model(seed)
    x, a = random_sequence(seed, 5)
    paths, probabilities = path_probabilities(model, x, a)
    posterior = probabilities / probabilities.sum()
    expected = np.zeros((N_ACTIONS, model.n_states, model.n_states))
    for path, p in zip(paths, posterior):
        for t in range(1, len(x)):
            expected[a[t - 1], path[t - 1], path[t]] += p
    np.testing.assert_allclose(model.expected_counts(x, a), expected, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_decode_returns_the_most_probable_clone_path(seed):
    model = random_model(seed)
    x, a = random_sequence(seed, 5)
    paths, probabilities = path_probabilities(model, x, a)
    np.testing.assert_array_equal(model.decode(x, a), paths[probabilities.argmax()])


def test_decode_breaks_ties_by_the_seeded_generator_and_stays_in_the_best_set():
    # no pseudocount and all-equal counts: every clone path has the same probability
    model = CSCG(N_CLONES, N_ACTIONS, pseudocount=0.0, init_counts=np.ones((N_ACTIONS, 6, 6)))
    x, a = np.array([0, 2, 2, 0]), np.zeros(4, dtype=int)
    decoded = {tuple(CSCG(N_CLONES, N_ACTIONS, init_counts=np.ones((N_ACTIONS, 6, 6)),
                          rng=np.random.default_rng(s)).decode(x, a)) for s in range(20)}
    paths, _ = path_probabilities(model, x, a)
    assert len(decoded) > 1
    assert decoded <= {tuple(p) for p in paths}
