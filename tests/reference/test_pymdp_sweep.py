"""The sweep: every case, several seeds, both pymdp APIs, every term at once (slow: ``pytest -m slow``).

The default reference checks use few, chosen cases; this runs the same comparisons over every model
shape in :data:`reference_models.CASES` and five seeds each, with policies of length 2, to 1e-8.
"""

import numpy as np
import pytest
from pymdp.legacy import algos as legacy_algos
from pymdp.legacy import control as legacy_control
from pymdp.legacy import utils as legacy_utils

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY, construct_policies

from reference_models import CASES, random_beliefs, random_model

TOLERANCE = 1e-8
SEEDS = range(5)
FLAGS = dict(use_utility=True, use_states_info_gain=True, use_param_info_gain=True)

pytestmark = pytest.mark.slow


def obj(arrays) -> np.ndarray:
    return legacy_utils.obj_array_from_list([np.asarray(a) for a in arrays])


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_posterior_and_policy_scores_match_legacy(case, seed):
    model = POMDP(**random_model(case, seed=seed, counts=True), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(seed + 1000)
    obs = [int(rng.integers(o)) for o in model.num_obs]
    prior = random_beliefs(rng, model.num_states)
    markov_blanket = {
        "A_factor_list": model.A_dependencies,
        "A_modality_list": [[m for m, d in enumerate(model.A_dependencies) if f in d] for f in range(model.num_factors)],
    }
    theirs = legacy_algos.run_vanilla_fpi_factorized(
        obj(model.A), obj([np.eye(n)[o] for o, n in zip(obs, model.num_obs)]), model.num_obs, model.num_states,
        markov_blanket, obj(prior), num_iter=10, compute_vfe=False,
    )
    qs = model.infer_states(obs, prior=prior, num_iter=10)
    for q, r in zip(qs, theirs):
        np.testing.assert_allclose(q, r, atol=TOLERANCE, rtol=0)
    policies = construct_policies(model.num_controls, 2)
    E = rng.dirichlet(np.ones(len(policies)))
    q_pi, neg_efe = legacy_control.update_posterior_policies_factorized(
        obj(qs), obj(model.A), obj(model.B), obj(model.C), model.A_dependencies, model.B_dependencies,
        list(policies), pA=obj(model.pA), pB=obj(model.pB), E=E, gamma=16.0, **FLAGS,
    )
    ours = POMDP(**{**model.to_pymdp(), "E": E}, conventions=PYMDP_LEGACY)
    np.testing.assert_allclose(ours.neg_efe(qs, policies, **FLAGS), neg_efe, atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(ours.infer_policies(qs, policies, **FLAGS)[0], q_pi, atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_posterior_and_policy_scores_match_pymdp_jax(pymdp_jax, case, seed):
    model = POMDP(**random_model(case, seed=seed, counts=True), conventions=PYMDP_JAX)
    rng = np.random.default_rng(seed + 2000)
    obs = [int(rng.integers(o)) for o in model.num_obs]
    prior = random_beliefs(rng, model.num_states)
    jnp = pymdp_jax.jnp
    theirs = pymdp_jax.algos.run_factorized_fpi(
        [jnp.asarray(a) for a in model.A], [jnp.asarray(np.eye(n)[o]) for o, n in zip(obs, model.num_obs)],
        [jnp.asarray(p) for p in prior], model.A_dependencies, num_iter=16,
    )
    qs = model.infer_states(obs, prior=prior, num_iter=16)
    for q, r in zip(qs, theirs):
        np.testing.assert_allclose(q, np.asarray(r), atol=TOLERANCE, rtol=0)
    policies = construct_policies(model.num_controls, 2)
    E = rng.dirichlet(np.ones(len(policies)))
    q_pi, neg_efe = pymdp_jax.control.update_posterior_policies(
        jnp.asarray(policies), [jnp.asarray(q) for q in qs], [jnp.asarray(a) for a in model.A],
        [jnp.asarray(b) for b in model.B], [jnp.asarray(c) for c in model.C], jnp.asarray(E),
        [jnp.asarray(p) for p in model.pA], [jnp.asarray(p) for p in model.pB],
        model.A_dependencies, model.B_dependencies, gamma=16.0, **FLAGS,
    )
    ours = POMDP(**{**model.to_pymdp(), "E": E})
    np.testing.assert_allclose(ours.neg_efe(qs, policies, **FLAGS), np.asarray(neg_efe), atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(ours.infer_policies(qs, policies, **FLAGS)[0], np.asarray(q_pi), atol=TOLERANCE, rtol=0)
