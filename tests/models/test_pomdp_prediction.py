"""Prediction of next states and outcomes against enumeration (tolerance 1e-12: exact sums)."""

import numpy as np
import pytest

from pomdp_test_models import brute_outcomes, brute_predict_states, random_beliefs, random_pomdp

EXACT = 1e-12


def test_predicted_states_follow_the_transition_dependencies():
    model = random_pomdp(0)  # factor 1's transition reads factors 1 and 0
    qs = random_beliefs(np.random.default_rng(1), model.num_states)
    for action in ([0, 0], [2, 1], [1, 0]):
        predicted = model.predict_states(qs, np.array(action))
        for ours, expected in zip(predicted, brute_predict_states(model, qs, action)):
            np.testing.assert_allclose(ours, expected, atol=EXACT)


def test_predicted_outcomes_follow_the_likelihood_dependencies():
    model = random_pomdp(2)
    qs = random_beliefs(np.random.default_rng(3), model.num_states)
    for m, qo in enumerate(model.predict_obs(qs)):
        expected = brute_outcomes(model, qs, [m])
        np.testing.assert_allclose(qo, [expected[(o,)] for o in range(model.num_obs[m])], atol=EXACT)


def test_a_batch_of_beliefs_is_predicted_row_by_row():
    model = random_pomdp(4)
    rng = np.random.default_rng(5)
    beliefs = [random_beliefs(rng, model.num_states) for _ in range(3)]
    batch = [np.stack([b[f] for b in beliefs]) for f in range(2)]
    actions = np.array([[0, 1], [2, 0], [1, 1]])
    states, outcomes = model.predict_states(batch, actions), model.predict_obs(batch)
    for i, b in enumerate(beliefs):
        for f, q in enumerate(model.predict_states(b, actions[i])):
            np.testing.assert_allclose(states[f][i], q, atol=EXACT)
        for m, qo in enumerate(model.predict_obs(b)):
            np.testing.assert_allclose(outcomes[m][i], qo, atol=EXACT)


@pytest.mark.parametrize(
    "action, error, message",
    [
        (np.array([0]), ValueError, r"action must have shape \(2,\)"),
        (np.array([3, 0]), ValueError, r"action for factor 0 must be in 0..2"),
        (np.array([0.0, 1.0]), TypeError, r"integer action indices"),
    ],
)
def test_bad_actions_are_refused(action, error, message):
    model = random_pomdp(6)
    with pytest.raises(error, match=message):
        model.predict_states(model.D, action)


def test_beliefs_of_the_wrong_size_are_refused():
    model = random_pomdp(7)
    with pytest.raises(ValueError, match=r"qs\[1\] must have shape \(2,\), got \(3,\)"):
        model.predict_obs([np.full(3, 1 / 3), np.full(3, 1 / 3)])
