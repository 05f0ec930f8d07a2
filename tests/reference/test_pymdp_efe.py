"""Expected free energy per policy and policy posteriors, number for number against both pymdp APIs.

Tolerance 1e-8 (float64 on both sides). Each term is checked alone (utility, state information gain,
novelty of ``pA`` and ``pB``) and then all together through the policy posterior. Conventions that
differ are matched by choosing ours (:data:`PYMDP_JAX` / :data:`PYMDP_LEGACY`), not by loosening the
tolerance: the utility (raw ``C`` in JAX, ``ln softmax(C)`` in legacy), the ambiguity's log floor
(``+exp(-16)`` in legacy's ``spm_MDP_G``: 1e-7 on these matrices, far above the tolerance), the novelty
weight (exact in JAX, ``1/a - 1/a0`` in legacy) and the layout of a time-varying ``C``.
"""

import numpy as np
import pytest
from pymdp.legacy import control as legacy_control
from pymdp.legacy import utils as legacy_utils

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY, construct_policies

from reference_models import random_beliefs, random_model

TOLERANCE = 1e-8
TERMS = {
    "utility": dict(use_utility=True, use_states_info_gain=False, use_param_info_gain=False),
    "states_info_gain": dict(use_utility=False, use_states_info_gain=True, use_param_info_gain=False),
    "novelty": dict(use_utility=False, use_states_info_gain=False, use_param_info_gain=True),
}
CASES = ["one_factor_two_modalities", "two_factors_coupled"]


def obj(arrays) -> np.ndarray:
    return legacy_utils.obj_array_from_list([np.asarray(a) for a in arrays])


def setting(case: str, seed: int, conventions, policy_len: int = 2):
    model = POMDP(**random_model(case, seed=seed, counts=True), conventions=conventions)
    rng = np.random.default_rng(seed + 100)
    qs = random_beliefs(rng, model.num_states)
    policies = construct_policies(model.num_controls, policy_len)
    return model, qs, policies


def jax_posterior(pymdp_jax, model, qs, policies, E, gamma, **flags):
    jnp = pymdp_jax.jnp
    return pymdp_jax.control.update_posterior_policies(
        jnp.asarray(policies),
        [jnp.asarray(q) for q in qs],
        [jnp.asarray(a) for a in model.A],
        [jnp.asarray(b) for b in model.B],
        [jnp.asarray(c) for c in model.C],
        jnp.asarray(E),
        [jnp.asarray(p) for p in model.pA],
        [jnp.asarray(p) for p in model.pB],
        model.A_dependencies,
        model.B_dependencies,
        gamma=gamma,
        **flags,
    )


def legacy_posterior(model, qs, policies, E, gamma, **flags):
    return legacy_control.update_posterior_policies_factorized(
        obj(qs),
        obj(model.A),
        obj(model.B),
        obj([c.T for c in model.C]),  # legacy's time-varying C is (num_obs, T)
        model.A_dependencies,
        model.B_dependencies,
        list(policies),
        pA=obj(model.pA),
        pB=obj(model.pB),
        E=E,
        gamma=gamma,
        **flags,
    )


@pytest.mark.parametrize("term", sorted(TERMS))
@pytest.mark.parametrize("case", CASES)
def test_each_term_matches_pymdp_jax(pymdp_jax, case, term):
    model, qs, policies = setting(case, seed=1, conventions=PYMDP_JAX)
    E = np.full(len(policies), 1.0 / len(policies))
    _, theirs = jax_posterior(pymdp_jax, model, qs, policies, E, 16.0, **TERMS[term])
    np.testing.assert_allclose(model.neg_efe(qs, policies, **TERMS[term]), np.asarray(theirs), atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("term", sorted(TERMS))
@pytest.mark.parametrize("case", CASES)
def test_each_term_matches_legacy(case, term):
    model, qs, policies = setting(case, seed=2, conventions=PYMDP_LEGACY)
    E = np.full(len(policies), 1.0 / len(policies))
    _, theirs = legacy_posterior(model, qs, policies, E, 16.0, **TERMS[term])
    np.testing.assert_allclose(model.neg_efe(qs, policies, **TERMS[term]), theirs, atol=TOLERANCE, rtol=0)


def test_policy_posterior_matches_pymdp_jax_with_every_term_and_a_policy_prior(pymdp_jax):
    model, qs, policies = setting("two_factors_coupled", seed=3, conventions=PYMDP_JAX)
    E = np.random.default_rng(4).dirichlet(np.ones(len(policies)))
    flags = dict(use_utility=True, use_states_info_gain=True, use_param_info_gain=True)
    q_pi, _ = jax_posterior(pymdp_jax, model, qs, policies, E, 4.0, **flags)
    ours = POMDP(**{**model.to_pymdp(), "E": E}).policy_posterior(model.neg_efe(qs, policies, **flags), gamma=4.0)
    np.testing.assert_allclose(ours, np.asarray(q_pi), atol=TOLERANCE, rtol=0)


def test_policy_posterior_matches_legacy_with_every_term_and_a_policy_prior():
    model, qs, policies = setting("two_factors_coupled", seed=5, conventions=PYMDP_LEGACY)
    E = np.random.default_rng(6).dirichlet(np.ones(len(policies)))
    flags = dict(use_utility=True, use_states_info_gain=True, use_param_info_gain=True)
    q_pi, _ = legacy_posterior(model, qs, policies, E, 4.0, **flags)
    ours = POMDP(**{**model.to_pymdp(), "E": E}, conventions=PYMDP_LEGACY)
    np.testing.assert_allclose(ours.policy_posterior(ours.neg_efe(qs, policies, **flags), gamma=4.0), q_pi, atol=TOLERANCE, rtol=0)


def test_time_varying_preferences_match_both_apis(pymdp_jax):
    # Our C[m] is (T, num_obs) with row t for policy step t, as in JAX; legacy's is its transpose.
    kwargs = random_model("one_factor_two_modalities", seed=7, counts=True)
    rng = np.random.default_rng(8)
    kwargs["C"] = [rng.normal(size=(2, c.size)) for c in kwargs["C"]]
    qs = random_beliefs(rng, (5,))
    policies = construct_policies([4], 2)
    E = np.full(len(policies), 1.0 / len(policies))
    jax_model = POMDP(**kwargs, conventions=PYMDP_JAX)
    legacy_model = POMDP(**kwargs, conventions=PYMDP_LEGACY)
    _, jax_theirs = jax_posterior(pymdp_jax, jax_model, qs, policies, E, 16.0, **TERMS["utility"])
    _, legacy_theirs = legacy_posterior(legacy_model, qs, policies, E, 16.0, **TERMS["utility"])
    np.testing.assert_allclose(jax_model.neg_efe(qs, policies, **TERMS["utility"]), np.asarray(jax_theirs), atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(legacy_model.neg_efe(qs, policies, **TERMS["utility"]), legacy_theirs, atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_full"])
def test_joint_outcome_information_gain_matches_legacy_spm_mdp_g(case):
    # Legacy's non-factorised calc_states_info_gain runs spm_MDP_G on all modalities at once: the
    # mutual information between the joint outcome and the states.
    model, qs, policies = setting(case, seed=9, conventions=PYMDP_LEGACY)
    theirs = [
        legacy_control.calc_states_info_gain(
            obj(model.A), legacy_control.get_expected_states_interactions(obj(qs), obj(model.B), model.B_dependencies, p)
        )
        for p in policies
    ]
    ours = model.neg_efe(qs, policies, use_utility=False, states_info_gain="joint")
    np.testing.assert_allclose(ours, theirs, atol=TOLERANCE, rtol=0)


def test_legacy_ambiguity_floor_is_needed_to_match_legacy():
    # Legacy's ambiguity uses log(p + exp(-16)): with JAX's floor our information gain moves by
    # ~1e-7 per modality, beyond the tolerance, so the floor is part of the legacy conventions.
    model, qs, policies = setting("one_factor_two_modalities", seed=10, conventions=PYMDP_LEGACY)
    E = np.full(len(policies), 1.0 / len(policies))
    _, theirs = legacy_posterior(model, qs, policies, E, 16.0, **TERMS["states_info_gain"])
    model.conventions = PYMDP_JAX
    gap = np.abs(model.neg_efe(qs, policies, **TERMS["states_info_gain"]) - theirs).max()
    assert gap > 10 * TOLERANCE
