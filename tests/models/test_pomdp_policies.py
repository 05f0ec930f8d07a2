"""Policies, the policy posterior and action selection (hand-worked cases and seeded sampling)."""

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, construct_policies
from aifgraph.planners import PrefixTree

from pomdp_test_models import random_pomdp


def test_policies_enumerate_actions_with_the_last_factor_fastest():
    policies = construct_policies([2, 3], 1)
    assert policies.shape == (6, 1, 2)
    assert policies[:, 0].tolist() == [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [1, 2]]
    assert construct_policies([2, 1], 3).shape == (8, 3, 2)


def test_policy_tree_numbers_shared_prefixes_once():
    policies = np.array([[[0], [1]], [[0], [0]], [[1], [1]], [[0], [1]]])
    tree = PrefixTree.from_policies(policies)
    assert [len(p) for p in tree.parents] == [2, 3]  # first actions {0, 1}; prefixes {01, 00, 11}
    assert tree.nodes[0].tolist() == [0, 0, 1, 0]
    assert tree.nodes[1][0] == tree.nodes[1][3]  # identical policies share every node
    prefix = lambda t, n: tuple(tree.actions[t][n])  # noqa: E731
    for p, policy in enumerate(policies):
        node = tree.nodes[1][p]
        assert prefix(1, node) == tuple(policy[1]) and tree.parents[1][node] == tree.nodes[0][p]


def hand_model(E=None) -> POMDP:
    return POMDP([np.eye(2)], [np.stack([np.eye(2), np.eye(2)[::-1]], axis=2)], E=E)


def test_policy_posterior_is_a_softmax_of_precision_weighted_scores_and_log_prior():
    model = hand_model(E=np.array([0.2, 0.8]))
    q_pi = model.policy_posterior(np.array([1.0, 0.5]), gamma=2.0)
    expected = np.exp([2.0 + np.log(0.2), 1.0 + np.log(0.8)])
    np.testing.assert_allclose(q_pi, expected / expected.sum(), atol=1e-12)


def test_policy_prior_must_match_the_number_of_policies():
    with pytest.raises(ValueError, match=r"E has 2 entries but neg_efe scores 3 policies"):
        hand_model(E=np.array([0.5, 0.5])).policy_posterior(np.zeros(3))


def test_deterministic_marginal_selection_takes_the_most_probable_first_action():
    model = random_pomdp(0)  # actions: 3 for factor 0, 2 for factor 1
    policies = construct_policies(model.num_controls, 1)  # [a0, a1] = 00 01 10 11 20 21
    # dyadic numbers, so that the tie is exact: marginals a0 (0.25, 0.375, 0.375), a1 (0.375, 0.625)
    q_pi = np.array([0.125, 0.125, 0.0625, 0.3125, 0.1875, 0.1875])
    assert model.sample_action(q_pi, policies).tolist() == [1, 1]  # tie between a0 = 1 and 2: lowest


def test_deterministic_full_selection_takes_the_first_action_of_the_best_policy():
    model = random_pomdp(1)
    policies = construct_policies(model.num_controls, 2)
    q_pi = np.full(len(policies), 0.5 / (len(policies) - 1))
    q_pi[17] = 0.5
    assert model.sample_action(q_pi, policies, mode="full").tolist() == policies[17, 0].tolist()


def test_stochastic_selection_is_reproducible_from_the_seed():
    model = random_pomdp(2)
    policies = construct_policies(model.num_controls, 1)
    q_pi = np.random.default_rng(3).dirichlet(np.ones(len(policies)))
    draw = lambda seed: model.sample_action(q_pi, policies, selection="stochastic", rng=np.random.default_rng(seed))  # noqa: E731
    assert [draw(4).tolist() for _ in range(3)] == [draw(4).tolist()] * 3


def test_stochastic_selection_samples_alpha_sharpened_marginals():
    # 4000 draws: each frequency has a standard error below 0.008, so 0.035 is a 4-sigma tolerance.
    model = hand_model()
    policies = construct_policies([2], 1)
    q_pi = np.array([0.6, 0.4])
    probabilities = model.action_probabilities(q_pi, policies, alpha=2.0)[0]
    np.testing.assert_allclose(probabilities, np.array([0.36, 0.16]) / 0.52, atol=1e-12)
    rng = np.random.default_rng(5)
    draws = [model.sample_action(q_pi, policies, selection="stochastic", alpha=2.0, rng=rng)[0] for _ in range(4000)]
    assert np.mean(draws) == pytest.approx(probabilities[1], abs=0.035)


def test_stochastic_selection_needs_a_generator():
    model = hand_model()
    policies = construct_policies([2], 1)
    with pytest.raises(ValueError, match=r"needs rng"):
        model.sample_action(np.array([0.5, 0.5]), policies, selection="stochastic")
    with pytest.raises(TypeError, match=r"rng must be a numpy.random.Generator"):
        model.sample_action(np.array([0.5, 0.5]), policies, selection="stochastic", rng=np.random.RandomState(0))


def test_policies_with_actions_out_of_range_are_refused():
    model = hand_model()
    with pytest.raises(ValueError, match=r"policies has action 2 for factor 0, which has 2 actions"):
        model.neg_efe(model.D, np.array([[[2]]]))


def test_policies_of_the_wrong_shape_are_refused():
    with pytest.raises(ValueError, match=r"policies must have shape \(num_policies, policy_len, num_factors=1\)"):
        hand_model().neg_efe([np.array([0.5, 0.5])], np.zeros((3, 2), dtype=int))


def test_pymdps_argument_order_is_refused_naming_policy_len():
    # pymdp's construct_policies(num_states, num_controls): the second argument is not a policy length
    with pytest.raises(TypeError, match=r"policy_len must be an int, got \[3, 1\].*construct_policies\(\[3, 1\]\)"):
        construct_policies([3, 2], [3, 1])


@pytest.mark.parametrize("num_controls, policy_len, name", [(3, 1, "num_controls"), ([3], 2.0, "policy_len"),
                                                            ([3], True, "policy_len")])
def test_arguments_of_the_wrong_type_are_refused_by_name(num_controls, policy_len, name):
    with pytest.raises(TypeError, match=name):
        construct_policies(num_controls, policy_len)
