"""Expected free energy against enumeration, and the policy-level sum against step-by-step scoring.

Tolerance 1e-10 where both sides are exact sums (rounding near 1e-15); the Monte Carlo check of the
Dirichlet weight says its own tolerance.
"""

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, PYMDP_LEGACY, Conventions, construct_policies

from pomdp_test_models import brute_mutual_information, brute_outcomes, brute_predict_states, random_beliefs, random_pomdp

EXACT = 1e-10
UTILITY = dict(use_utility=True, use_states_info_gain=False, use_param_info_gain=False)
INFO_GAIN = dict(use_utility=False, use_states_info_gain=True, use_param_info_gain=False)
NOVELTY = dict(use_utility=False, use_states_info_gain=False, use_param_info_gain=True)


def one_step_policies(model: POMDP) -> np.ndarray:
    return construct_policies(model.num_controls, 1)


def test_utility_is_the_expected_preference_of_predicted_outcomes():
    model = random_pomdp(0)
    qs = random_beliefs(np.random.default_rng(1), model.num_states)
    policies = one_step_policies(model)
    expected = []
    for policy in policies:
        predicted = brute_predict_states(model, qs, policy[0])
        expected.append(
            sum(p * model.C[m][o[0]] for m in range(3) for o, p in brute_outcomes(model, predicted, [m]).items())
        )
    np.testing.assert_allclose(model.neg_efe(qs, policies, **UTILITY), expected, atol=EXACT)


def test_state_information_gain_is_the_mutual_information_of_each_modality():
    model = random_pomdp(2)
    qs = random_beliefs(np.random.default_rng(3), model.num_states)
    policies = one_step_policies(model)
    expected = [
        sum(brute_mutual_information(model, brute_predict_states(model, qs, p[0]), [m]) for m in range(3))
        for p in policies
    ]
    np.testing.assert_allclose(model.neg_efe(qs, policies, **INFO_GAIN), expected, atol=EXACT)


def test_joint_information_gain_is_the_mutual_information_of_the_joint_outcome():
    model = random_pomdp(4)
    qs = random_beliefs(np.random.default_rng(5), model.num_states)
    policies = one_step_policies(model)
    expected = [brute_mutual_information(model, brute_predict_states(model, qs, p[0]), [0, 1, 2]) for p in policies]
    ours = model.neg_efe(qs, policies, states_info_gain="joint", **INFO_GAIN)
    np.testing.assert_allclose(ours, expected, atol=EXACT)
    # two modalities read factor 0: their information overlaps, so the joint gain is smaller
    assert (ours < model.neg_efe(qs, policies, **INFO_GAIN) - 1e-6).all()


def test_exact_novelty_is_the_information_about_a_column_for_a_known_state():
    # For a state known for sure, pymdp 1.0's weight gives I(A[:, s]; o) under the Dirichlet
    # posterior: H[E A] - E H[A]. Checked by Monte Carlo over 200k Dirichlet draws; the standard
    # error of the mean entropy is ~1e-3 here, so 5e-3 is a 5-sigma tolerance.
    counts = np.array([[1.0, 4.0], [2.0, 0.5], [0.5, 1.5]])
    model = POMDP([counts / counts.sum(0)], [np.eye(2)[:, :, None]], pA=[counts])
    novelty = model.neg_efe([np.array([1.0, 0.0])], np.zeros((1, 1, 1), dtype=int), **NOVELTY)[0]
    column = counts[:, 0]
    draws = np.random.default_rng(6).dirichlet(column, size=200_000)
    mean = column / column.sum()
    mutual_information = -(mean * np.log(mean)).sum() + (draws * np.log(draws)).sum(axis=1).mean()
    assert novelty == pytest.approx(mutual_information, abs=5e-3)


def test_inverse_novelty_is_legacys_one_over_a_weight():
    # Hand-worked: column a = (1, 3), state known: sum_o (a_o / a0) (1/a_o - 1/a0) = (2 - 1) / 4.
    counts = np.array([[1.0], [3.0]])
    model = POMDP([counts / 4.0], [np.ones((1, 1, 1))], pA=[counts], conventions=Conventions(novelty="inverse"))
    assert model.neg_efe([np.array([1.0])], np.zeros((1, 1, 1), dtype=int), **NOVELTY)[0] == pytest.approx(0.25, abs=EXACT)


def test_transition_novelty_is_zero_where_counts_are_zero():
    # pB has counts only for action 0: a policy taking action 1 learns nothing about pB (pymdp masks
    # the weight by pB > 0), one taking action 0 does.
    pB = np.zeros((2, 2, 2))
    pB[:, :, 0] = [[1.0, 2.0], [3.0, 1.0]]
    B = np.stack([pB[:, :, 0] / pB[:, :, 0].sum(0), np.eye(2)], axis=2)
    model = POMDP([np.eye(2)], [B], pB=[pB])
    novelty = model.neg_efe([np.array([0.5, 0.5])], np.array([[[0]], [[1]]]), **NOVELTY)
    assert novelty[0] > 0.1 and novelty[1] == 0.0


def test_policy_neg_efe_is_the_sum_of_its_steps():
    model = random_pomdp(7, counts=True)
    qs = random_beliefs(np.random.default_rng(8), model.num_states)
    rng = np.random.default_rng(9)
    policies = np.stack([rng.integers(0, u, size=(12, 3)) for u in model.num_controls], axis=2)
    flags = dict(use_utility=True, use_states_info_gain=True, use_param_info_gain=True)
    expected = []
    for policy in policies:
        beliefs, total = qs, 0.0
        for t, action in enumerate(policy):
            beliefs, score = model.step_neg_efe(beliefs, action, t, **flags)
            total += score
        expected.append(total)
    np.testing.assert_allclose(model.neg_efe(qs, policies, **flags), expected, atol=EXACT)


def test_step_of_a_batch_scores_each_belief_as_if_alone():
    model = random_pomdp(10)
    rng = np.random.default_rng(11)
    beliefs = [random_beliefs(rng, model.num_states) for _ in range(4)]
    actions = np.array([[0, 1], [2, 0], [1, 1], [0, 0]])
    batch = [np.stack([b[f] for b in beliefs]) for f in range(2)]
    predicted, scores = model.step_neg_efe(batch, actions)
    for i, b in enumerate(beliefs):
        alone, score = model.step_neg_efe(b, actions[i])
        assert scores[i] == pytest.approx(score, abs=EXACT)
        for f in range(2):
            np.testing.assert_allclose(predicted[f][i], alone[f], atol=EXACT)


def test_log_softmax_utility_shifts_neg_efe_but_not_the_policy_posterior():
    raw = random_pomdp(12)
    legacy_utility = random_pomdp(12, conventions=Conventions(utility="log_softmax"))
    qs = random_beliefs(np.random.default_rng(13), raw.num_states)
    policies = construct_policies(raw.num_controls, 2)
    shift = -2 * sum(np.log(np.exp(c).sum()) for c in raw.C)  # two steps of -logsumexp(C_m)
    np.testing.assert_allclose(legacy_utility.neg_efe(qs, policies), raw.neg_efe(qs, policies) + shift, atol=EXACT)
    np.testing.assert_allclose(
        legacy_utility.infer_policies(qs, policies)[0], raw.infer_policies(qs, policies)[0], atol=EXACT
    )


def test_time_varying_preferences_use_row_t_at_step_t():
    base = random_pomdp(14, num_states=(3,), num_obs=(2,), num_controls=(2,), A_dependencies=((0,),), B_dependencies=((0,),))
    C = np.array([[1.0, -1.0], [0.0, 3.0]])
    model = POMDP(base.to_pymdp()["A"], base.to_pymdp()["B"], C=[C], C_layout="jax")  # row t for step t
    qs = [np.array([0.2, 0.5, 0.3])]
    policy = np.array([[[1], [0]]])
    first = brute_predict_states(model, qs, [1])
    second = brute_predict_states(model, first, [0])
    expected = model.A[0] @ first[0] @ C[0] + model.A[0] @ second[0] @ C[1]
    assert model.neg_efe(qs, policy, **UTILITY)[0] == pytest.approx(expected, abs=EXACT)


def test_preferences_must_cover_every_policy_step():
    base = random_pomdp(15, num_states=(3,), num_obs=(2,), num_controls=(2,), A_dependencies=((0,),), B_dependencies=((0,),))
    model = POMDP(base.to_pymdp()["A"], base.to_pymdp()["B"], C=[np.zeros((1, 2))])
    with pytest.raises(ValueError, match=r"C\[0\] has preferences for 1 policy steps"):
        model.neg_efe([np.full(3, 1 / 3)], np.zeros((1, 2, 1), dtype=int))


def test_novelty_needs_dirichlet_counts():
    model = random_pomdp(16)
    with pytest.raises(ValueError, match=r"use_param_info_gain=True needs Dirichlet counts"):
        model.neg_efe(model.D, one_step_policies(model), use_param_info_gain=True)


def test_legacy_conventions_give_the_same_scores_on_the_same_numbers_up_to_their_floors():
    # The conventions differ only in floors and in the utility's constant shift: with the shift
    # removed, the two agree to the size of legacy's ambiguity floor exp(-16) ~ 1e-7 per modality.
    jax_model, legacy_model = random_pomdp(17), random_pomdp(17, conventions=PYMDP_LEGACY)
    qs = random_beliefs(np.random.default_rng(18), jax_model.num_states)
    policies = one_step_policies(jax_model)
    shift = -sum(np.log(np.exp(c).sum()) for c in jax_model.C)
    gap = np.abs(legacy_model.neg_efe(qs, policies) - jax_model.neg_efe(qs, policies) - shift).max()
    assert 1e-9 < gap < 1e-5


def test_a_steps_score_is_the_score_of_its_predicted_beliefs():
    # Without pB novelty a step's neg_efe depends on the predicted beliefs only (planner protocol:
    # predict_states, then score_beliefs).
    model = random_pomdp(19, counts=True)
    qs = random_beliefs(np.random.default_rng(20), model.num_states)
    action = np.array([1, 0])
    predicted, score = model.step_neg_efe(qs, action, use_param_info_gain=False)
    assert score == pytest.approx(model.score_beliefs(model.predict_states(qs, action)), abs=EXACT)
    assert model.score_beliefs(predicted) == pytest.approx(score, abs=EXACT)
