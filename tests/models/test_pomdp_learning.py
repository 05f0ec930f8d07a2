"""Dirichlet learning: counts gain the expected statistics and the matrices become the normalised counts."""

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, PYMDP_LEGACY, construct_policies

from pomdp_test_models import random_beliefs, random_pomdp

EXACT = 1e-12


def test_update_A_adds_the_outcome_times_the_state_beliefs():
    model = random_pomdp(0, counts=True)
    before = [p.copy() for p in model.pA]
    qs = random_beliefs(np.random.default_rng(1), model.num_states)
    model.update_A([2, 0, 1], qs, lr=0.5)
    for m, (obs, deps) in enumerate(zip([2, 0, 1], model.A_dependencies)):
        statistics = np.zeros(model.num_obs[m])
        statistics[obs] = 1.0
        for d in deps:
            statistics = np.multiply.outer(statistics, qs[d])
        np.testing.assert_allclose(model.pA[m], before[m] + 0.5 * statistics, atol=EXACT)
        np.testing.assert_allclose(model.A[m], model.pA[m] / model.pA[m].sum(axis=0), atol=EXACT)


def test_update_B_touches_only_the_action_taken():
    model = random_pomdp(2, counts=True)
    before = [p.copy() for p in model.pB]
    rng = np.random.default_rng(3)
    qs, qs_prev = random_beliefs(rng, model.num_states), random_beliefs(rng, model.num_states)
    model.update_B(qs, qs_prev, np.array([2, 1]))
    expected = np.multiply.outer(np.multiply.outer(qs[1], qs_prev[0]), qs_prev[1])  # B_dependencies[1] = [0, 1]
    np.testing.assert_allclose(model.pB[1][..., 1], before[1][..., 1] + expected, atol=EXACT)
    np.testing.assert_array_equal(model.pB[1][..., 0], before[1][..., 0])
    np.testing.assert_array_equal(model.pB[0][..., :2], before[0][..., :2])
    np.testing.assert_allclose(model.B[0], model.pB[0] / model.pB[0].sum(axis=0), atol=EXACT)


def test_update_D_adds_the_initial_beliefs():
    model = random_pomdp(4, counts=True)
    qs = random_beliefs(np.random.default_rng(5), model.num_states)
    model.update_D(qs, lr=2.0)
    for f in range(2):
        np.testing.assert_allclose(model.pD[f], 2.0 + 2.0 * qs[f], atol=EXACT)
        np.testing.assert_allclose(model.D[f], model.pD[f] / model.pD[f].sum(), atol=EXACT)


def test_legacy_masking_keeps_structural_zeros_of_A():
    A = np.array([[1.0, 0.5], [0.0, 0.5]])
    model = POMDP([A], [np.eye(2)[:, :, None]], pA=[A * 4.0], conventions=PYMDP_LEGACY)
    model.update_A([1], [np.array([0.5, 0.5])])
    assert model.A[0][1, 0] == 0.0 and model.pA[0][1, 1] == pytest.approx(2.5)


def test_without_masking_a_structural_zero_can_be_learned():
    A = np.array([[1.0, 0.5], [0.0, 0.5]])
    model = POMDP([A], [np.eye(2)[:, :, None]], pA=[A * 4.0])
    model.update_A([1], [np.array([0.5, 0.5])])
    assert model.pA[0][1, 0] == pytest.approx(0.5) and model.A[0][1, 0] > 0.0


def test_first_update_replaces_a_matrix_that_disagrees_with_its_counts():
    # As pymdp: A is used as given until the first update, then A = normalised pA everywhere.
    A = np.array([[0.9, 0.2], [0.1, 0.8]])
    model = POMDP([A], [np.eye(2)[:, :, None]], pA=[np.ones((2, 2))])
    np.testing.assert_array_equal(model.A[0], A)
    model.update_A([0], [np.array([1.0, 0.0])])
    np.testing.assert_allclose(model.A[0], [[2 / 3, 0.5], [1 / 3, 0.5]], atol=EXACT)


def test_learning_is_seen_by_the_next_expected_free_energy():
    model = random_pomdp(6, counts=True)
    qs = model.infer_states([0, 1, 2])
    policies = construct_policies(model.num_controls, 1)
    before = model.neg_efe(qs, policies, use_param_info_gain=True)
    model.update_A([0, 1, 2], qs, lr=10.0)
    assert not np.allclose(model.neg_efe(qs, policies, use_param_info_gain=True), before)


def test_updates_need_counts():
    model = random_pomdp(7)
    with pytest.raises(ValueError, match=r"update_A needs Dirichlet counts: create the model with pA="):
        model.update_A([0, 0, 0], model.D)


def test_negative_learning_rate_is_refused():
    model = random_pomdp(8, counts=True)
    with pytest.raises(ValueError, match=r"lr must be finite and >= 0"):
        model.update_D(model.D, lr=-1.0)
