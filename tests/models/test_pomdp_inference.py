"""State inference and free energy against enumeration of the joint states.

Tolerances: 1e-10 for results that are exact in exact arithmetic (closed forms, fixed points reached
to 1e-14); the beliefs are float64 and the models small, so rounding stays near 1e-15.
"""

import dataclasses
import itertools

import numpy as np
import pytest

from aifgraph.models.pomdp import PYMDP_JAX

from pomdp_test_models import joint_states, outcome_likelihood, product_belief, random_beliefs, random_pomdp

EXACT = 1e-10


def one_factor(seed=0, **kwargs):
    return random_pomdp(
        seed, num_states=(4,), num_obs=(3, 2), num_controls=(3,), A_dependencies=((0,), (0,)), B_dependencies=((0,),), **kwargs
    )


def test_fpi_with_one_factor_is_the_exact_posterior():
    model = one_factor()
    prior = random_beliefs(np.random.default_rng(1), (4,))
    posterior = prior[0] * model.A[0][2] * model.A[1][1]
    np.testing.assert_allclose(model.infer_states([2, 1], prior=prior)[0], posterior / posterior.sum(), atol=EXACT)


def test_fpi_is_exact_when_each_modality_reads_one_factor():
    model = random_pomdp(2, A_dependencies=((0,), (1,), (1,)), num_obs=(3, 2, 4))
    obs = [1, 0, 3]
    joint = np.zeros(model.num_states)
    for s in joint_states(model.num_states):
        joint[s] = product_belief(model.D, s) * np.prod([outcome_likelihood(model, m, s)[o] for m, o in enumerate(obs)])
    joint /= joint.sum()
    qs = model.infer_states(obs, num_iter=4)
    np.testing.assert_allclose(qs[0], joint.sum(axis=1), atol=EXACT)
    np.testing.assert_allclose(qs[1], joint.sum(axis=0), atol=EXACT)


def test_fpi_converges_to_the_mean_field_fixed_point():
    # ln q_f = ln prior_f + sum_m E_{q other factors}[ln A_m(o_m | s)] + const, by enumeration.
    model = random_pomdp(3)
    obs = [2, 1, 0]
    qs = model.infer_states(obs, num_iter=200)
    for f in range(2):
        expected = np.log(model.D[f]).copy()
        for s in joint_states(model.num_states):
            others = product_belief(qs, s) / qs[f][s[f]]
            expected[s[f]] += others * sum(np.log(outcome_likelihood(model, m, s)[o]) for m, o in enumerate(obs))
        expected = np.exp(expected - expected.max())
        np.testing.assert_allclose(qs[f], expected / expected.sum(), atol=EXACT)


def test_one_step_free_energy_is_kl_to_the_posterior_minus_log_evidence():
    model = one_factor(4)
    q = random_beliefs(np.random.default_rng(5), (4,))
    joint = model.D[0] * model.A[0][0] * model.A[1][1]
    evidence = joint.sum()
    posterior = joint / evidence
    kl = float(q[0] @ (np.log(q[0]) - np.log(posterior)))
    assert model.vfe(q, [0, 1]) == pytest.approx(kl - np.log(evidence), abs=EXACT)
    assert model.vfe(model.infer_states([0, 1]), [0, 1]) == pytest.approx(-np.log(evidence), abs=EXACT)


def test_window_free_energy_matches_enumeration_of_state_sequences():
    model = random_pomdp(6, num_states=(3, 2), num_obs=(2, 3), A_dependencies=((0,), (0, 1)))
    rng = np.random.default_rng(7)
    steps = 3
    qs = [np.stack([random_beliefs(rng, (n,))[0] for _ in range(steps)]) for n in model.num_states]
    obs = [[1, 0, 1], [2, 2, 0]]
    actions = np.array([[2, 1], [0, 0]])
    expected = 0.0
    for sequence in itertools.product(joint_states(model.num_states), repeat=steps):
        q = np.prod([qs[f][t, s[f]] for t, s in enumerate(sequence) for f in range(2)])
        log_joint = sum(np.log(model.D[f][sequence[0][f]]) for f in range(2))
        for t, s in enumerate(sequence):
            log_joint += sum(np.log(outcome_likelihood(model, m, s)[obs[m][t]]) for m in range(2))
            if t > 0:
                prev = sequence[t - 1]
                for f, deps in enumerate(model.B_dependencies):
                    log_joint += np.log(model.B[f][(s[f], *[prev[d] for d in deps], actions[t - 1, f])])
        expected += q * (np.log(q) - log_joint)
    assert model.vfe(qs, obs, past_actions=actions) == pytest.approx(expected, abs=EXACT)


def test_mmp_reaches_its_defining_fixed_point():
    # One factor: ln q_t = ln A(o_t) + w_t ln(B q_t-1 or D) + 1/2 ln(B~^T q_t+1), w_t = 1/2 but 1 at the end,
    # B~ = B normalised over the previous state (see models.pomdp.inference).
    model = one_factor(8)
    obs, actions = [[0, 2, 1, 1], [1, 1, 0, 1]], np.array([[0], [2], [1]])
    qs = model.infer_states(obs, method="mmp", past_actions=actions, num_iter=5000, tolerance=1e-15)[0]
    A0, A1, B, D = model.A[0], model.A[1], model.B[0], model.D[0]
    for t in range(4):
        target = np.log(A0[obs[0][t]]) + np.log(A1[obs[1][t]])
        forward = np.log(D) if t == 0 else np.log(B[:, :, actions[t - 1, 0]] @ qs[t - 1])
        target += (0.5 if t < 3 else 1.0) * forward
        if t < 3:
            b = B[:, :, actions[t, 0]]
            target += 0.5 * np.log((b / b.sum(axis=1, keepdims=True)).T @ qs[t + 1])
        expected = np.exp(target - target.max())
        np.testing.assert_allclose(qs[t], expected / expected.sum(), atol=EXACT)


def test_mmp_over_one_step_is_the_one_step_posterior():
    model = one_factor(9)
    window = model.infer_states([[1], [0]], method="mmp")
    np.testing.assert_allclose(window[0][0], model.infer_states([1, 0])[0], atol=EXACT)


def test_mmp_needs_past_actions_when_actions_matter():
    with pytest.raises(ValueError, match=r"past_actions is needed: the window has 2 transitions"):
        one_factor().infer_states([[0, 1, 2], [0, 0, 1]], method="mmp")


def test_mmp_past_actions_must_match_the_window():
    with pytest.raises(ValueError, match=r"past_actions must have shape \(2, 1\), got \(3, 1\)"):
        one_factor().infer_states([[0, 1, 2], [0, 0, 1]], method="mmp", past_actions=np.zeros((3, 1), dtype=int))


@pytest.mark.parametrize(
    "obs, message",
    [([0], r"obs must be 2 outcome indices"), ([0, 2], r"obs\[1\] = 2 is out of range for modality 1"), ([0.5, 1], r"integer outcome")],
)
def test_bad_observations_are_refused(obs, message):
    with pytest.raises(ValueError, match=message):
        one_factor().infer_states(obs)


@pytest.mark.parametrize("obs", [[True, 0], [0, np.True_], np.array([False, True])])
def test_a_boolean_is_not_an_outcome_index(obs):
    # True would otherwise be read as outcome 1 (bool is an int subclass)
    with pytest.raises(TypeError, match="booleans"):
        one_factor().infer_states(obs)


def test_prior_must_be_a_distribution_per_factor():
    with pytest.raises(ValueError, match=r"prior\[0\] must sum to 1"):
        one_factor().infer_states([0, 1], prior=[np.ones(4)])


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match=r"method must be 'fpi' or 'mmp'"):
        one_factor().infer_states([0, 1], method="vmp")


@pytest.mark.parametrize("dependencies", [
    dict(num_states=(4,), num_obs=(3, 2), num_controls=(2,), A_dependencies=((0,), (0,)), B_dependencies=((0,),)),
    dict(num_states=(3, 2), num_obs=(3, 2), num_controls=(3, 2), A_dependencies=((0,), (1,)),
         B_dependencies=((0,), (0, 1))),
])
def test_both_mmp_likelihood_messages_agree_when_no_modality_reads_two_factors(dependencies):
    # ln E_q[prod_m A_m] then differs from E_q[ln A] by a constant in each factor's states.
    ours = random_pomdp(50, **dependencies)
    spm = random_pomdp(50, **dependencies, conventions=dataclasses.replace(PYMDP_JAX, mmp_likelihood="log_expected"))
    rng = np.random.default_rng(51)
    obs = [rng.integers(0, n, size=3) for n in ours.num_obs]
    actions = np.stack([rng.integers(0, u, size=2) for u in ours.num_controls], axis=1)
    kwargs = dict(method="mmp", past_actions=actions, num_iter=500, tolerance=1e-14)
    for a, b in zip(ours.infer_states(obs, **kwargs), spm.infer_states(obs, **kwargs)):
        np.testing.assert_allclose(a, b, atol=1e-12, rtol=0)


def test_an_unknown_mmp_likelihood_message_is_refused():
    with pytest.raises(ValueError, match="mmp_likelihood"):
        dataclasses.replace(PYMDP_JAX, mmp_likelihood="joint")
