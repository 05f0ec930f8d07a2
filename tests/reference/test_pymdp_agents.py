"""Conversion to and from pymdp agents, and action selection, against both pymdp APIs.

A model handed to a pymdp ``Agent`` (``to_pymdp``) must make the agent compute what the model computes
on a full perception-action step, and reading an agent back (``from_pymdp``) must give the same
matrices. Action selection: deterministic choices are compared directly; a stochastic choice is
compared through the distribution it samples from (the two libraries' random streams differ).
Tolerance 1e-8.
"""

import numpy as np
import pytest
from pymdp.legacy import control as legacy_control
from pymdp.legacy.agent import Agent as LegacyAgent

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY, construct_policies

from reference_models import random_model

TOLERANCE = 1e-8


def test_a_jax_agent_built_from_the_model_agrees_on_a_step(pymdp_jax):
    model = POMDP(**random_model("two_factors_coupled", seed=1))
    jnp = pymdp_jax.jnp
    agent = pymdp_jax.agent.Agent(**model.to_pymdp("jax"), policy_len=2, gamma=16.0, num_iter=16)
    obs = [1, 0, 3]
    qs_theirs = agent.infer_states([jnp.asarray([o]) for o in obs], empirical_prior=agent.D)
    q_pi_theirs, neg_efe_theirs = agent.infer_policies(qs_theirs)
    qs = model.infer_states(obs, num_iter=16)
    q_pi, neg_efe = model.infer_policies(qs, construct_policies(model.num_controls, 2), gamma=16.0)
    for q, r in zip(qs, qs_theirs):
        np.testing.assert_allclose(q, np.asarray(r)[0, -1], atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(neg_efe, np.asarray(neg_efe_theirs)[0], atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(q_pi, np.asarray(q_pi_theirs)[0], atol=TOLERANCE, rtol=0)


def test_a_legacy_agent_built_from_the_model_agrees_on_a_step():
    model = POMDP(**random_model("one_factor_two_modalities", seed=2), conventions=PYMDP_LEGACY)
    agent = LegacyAgent(**model.to_pymdp("legacy"), policy_len=2)
    obs = [2, 1]
    qs_theirs = agent.infer_states(obs)
    q_pi_theirs, neg_efe_theirs = agent.infer_policies()
    action_theirs = agent.sample_action()
    qs = model.infer_states(obs)
    policies = construct_policies(model.num_controls, 2)
    q_pi, neg_efe = model.infer_policies(qs, policies, gamma=16.0)
    np.testing.assert_allclose(qs[0], qs_theirs[0], atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(neg_efe, neg_efe_theirs, atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(q_pi, q_pi_theirs, atol=TOLERANCE, rtol=0)
    np.testing.assert_array_equal(model.sample_action(q_pi, policies), action_theirs.astype(int))


def test_from_pymdp_reads_a_jax_agent_back(pymdp_jax):
    model = POMDP(**random_model("two_factors_coupled", seed=3, counts=True))
    agent = pymdp_jax.agent.Agent(**model.to_pymdp("jax"), policy_len=1)
    back = POMDP.from_pymdp(agent)
    assert back.conventions == PYMDP_JAX
    assert back.A_dependencies == model.A_dependencies and back.B_dependencies == model.B_dependencies
    for name in ("A", "B", "D", "pA", "pB"):
        for ours, theirs in zip(getattr(model, name), getattr(back, name)):
            np.testing.assert_allclose(theirs, ours, atol=TOLERANCE, rtol=0)


def test_from_pymdp_reads_a_legacy_agent_back_with_time_varying_preferences():
    kwargs = random_model("two_factors_coupled", seed=4, counts=True)
    kwargs["C"] = [np.random.default_rng(5).normal(size=(3, c.size)) for c in kwargs["C"]]
    model = POMDP(**kwargs, C_layout="jax", conventions=PYMDP_LEGACY)  # C[0] is square: row t for step t
    agent = LegacyAgent(**model.to_pymdp("legacy"), policy_len=3)
    assert agent.C[0].shape == (model.num_obs[0], 3)  # legacy's layout: (num_obs, T)
    back = POMDP.from_pymdp(agent)
    assert back.conventions == PYMDP_LEGACY
    for name in ("A", "B", "C", "D", "pA", "pB", "pD"):
        for ours, theirs in zip(getattr(model, name), getattr(back, name)):
            np.testing.assert_allclose(theirs, ours, atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("mode", ["marginal", "full"])
def test_stochastic_selection_samples_the_legacy_distribution(mode):
    model = POMDP(**random_model("two_factors_coupled", seed=6), conventions=PYMDP_LEGACY)
    policies = construct_policies(model.num_controls, 2)
    q_pi = np.random.default_rng(7).dirichlet(np.ones(len(policies)) * 0.3)
    if mode == "marginal":
        _, theirs = legacy_control._sample_action_test(
            q_pi, list(policies), model.num_controls, action_selection="stochastic", alpha=3.0
        )
        theirs = list(theirs)
    else:
        _, p_policies = legacy_control._sample_policy_test(
            q_pi, list(policies), model.num_controls, action_selection="stochastic", alpha=3.0
        )
        theirs = [p_policies]
    ours = model.action_probabilities(q_pi, policies, mode=mode, alpha=3.0)
    for p, r in zip(ours, theirs):
        np.testing.assert_allclose(p, r, atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("mode", ["marginal", "full"])
def test_deterministic_selection_matches_pymdp_jax(pymdp_jax, mode):
    model = POMDP(**random_model("two_factors_coupled", seed=8))
    policies = construct_policies(model.num_controls, 2)
    q_pi = np.random.default_rng(9).dirichlet(np.ones(len(policies)))
    jnp = pymdp_jax.jnp
    if mode == "marginal":
        theirs = pymdp_jax.control.sample_action(jnp.asarray(policies), model.num_controls, jnp.asarray(q_pi))
    else:
        theirs = pymdp_jax.control.sample_policy(jnp.asarray(policies), jnp.asarray(q_pi))
    np.testing.assert_array_equal(model.sample_action(q_pi, policies, mode=mode), np.asarray(theirs))


def test_action_marginals_match_pymdp_jax(pymdp_jax):
    # The stochastic JAX choice draws from softmax(alpha * log(marginal)); the marginals must agree.
    model = POMDP(**random_model("two_factors_coupled", seed=10))
    policies = construct_policies(model.num_controls, 2)
    q_pi = np.random.default_rng(11).dirichlet(np.ones(len(policies)))
    theirs = pymdp_jax.control.get_marginals(pymdp_jax.jnp.asarray(q_pi), pymdp_jax.jnp.asarray(policies), model.num_controls)
    ours = model.action_probabilities(q_pi, policies, mode="marginal", alpha=1.0)
    for p, r in zip(ours, theirs):
        np.testing.assert_allclose(p, np.asarray(r), atol=TOLERANCE, rtol=0)


def test_from_pymdp_reads_a_float32_jax_agent(pymdp_jax):
    # float32 is pymdp JAX's default; its matrices are checked with float32's tolerance.
    model = POMDP(**random_model("two_factors_coupled", seed=12))
    jnp = pymdp_jax.jnp
    kwargs = model.to_pymdp("jax")
    for key in ("A", "B", "C", "D"):
        kwargs[key] = [jnp.asarray(x, dtype=jnp.float32) for x in kwargs[key]]
    kwargs["A"] = [a / a.sum(axis=0) for a in kwargs["A"]]  # renormalised in float32, as JAX code does
    agent = pymdp_jax.agent.Agent(**kwargs, policy_len=1)
    assert agent.A[0].dtype == jnp.float32
    back = POMDP.from_pymdp(agent)
    for ours, theirs in zip(model.A + model.B, back.A + back.B):
        np.testing.assert_allclose(theirs, ours, atol=1e-6, rtol=0)  # float32 rounding
