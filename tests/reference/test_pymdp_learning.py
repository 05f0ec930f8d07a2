"""Dirichlet learning of ``A``, ``B`` and ``D``, number for number against both pymdp APIs.

Both counts and the renormalised matrices are compared, to 1e-8 (JAX clips counts at eps before
normalising, which moves a zero entry by ~1e-16). Every model here has a structural zero in ``A[0]``
and ``B[0]`` on the path of the update: legacy pymdp keeps it at zero (masked update,
:data:`PYMDP_LEGACY`), JAX pymdp does not (:data:`PYMDP_JAX`); each is matched by its convention.
"""

import numpy as np
import pytest
from pymdp.legacy import learning as legacy_learning
from pymdp.legacy import utils as legacy_utils

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY

from reference_models import random_beliefs, random_model

TOLERANCE = 1e-8
LEARNING_RATE = 0.7


def obj(arrays) -> np.ndarray:
    return legacy_utils.obj_array_from_list([np.asarray(a) for a in arrays])


def with_structural_zeros(case: str, seed: int) -> dict:
    """A random model whose ``A[0][0, 0...]`` and ``B[0][0, 0..., 0]`` are zero (and their counts)."""
    kwargs = random_model(case, seed=seed, counts=True)
    for name, counts in (("A", "pA"), ("B", "pB")):
        matrix = kwargs[name][0]
        corner = (0,) * matrix.ndim
        kwargs[counts][0][corner] = 0.0
        matrix[corner] = 0.0
        matrix /= matrix.sum(axis=0)
    return kwargs


def observation_hitting_the_zeros(model: POMDP, rng) -> tuple[list[int], list[np.ndarray]]:
    obs = [0] + [int(rng.integers(o)) for o in model.num_obs[1:]]
    return obs, random_beliefs(rng, model.num_states)


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_coupled"])
def test_update_A_matches_pymdp_jax_without_masking(pymdp_jax, case):
    model = POMDP(**with_structural_zeros(case, seed=1), conventions=PYMDP_JAX)
    obs, qs = observation_hitting_the_zeros(model, np.random.default_rng(2))
    jnp = pymdp_jax.jnp
    pA, A = pymdp_jax.learning.update_obs_likelihood_dirichlet(
        [jnp.asarray(p) for p in model.pA],
        [jnp.asarray(a) for a in model.A],
        [jnp.asarray([o]) for o in obs],
        [jnp.asarray(q[None]) for q in qs],
        A_dependencies=model.A_dependencies,
        categorical_obs=False,
        num_obs=model.num_obs,
        lr=LEARNING_RATE,
    )
    model.update_A(obs, qs, lr=LEARNING_RATE)
    assert model.A[0][(0,) * model.A[0].ndim] > 0.0
    for ours, theirs in zip(model.pA + model.A, list(pA) + list(A)):
        np.testing.assert_allclose(ours, np.asarray(theirs), atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_coupled"])
def test_update_A_matches_legacy_keeping_structural_zeros(case):
    model = POMDP(**with_structural_zeros(case, seed=3), conventions=PYMDP_LEGACY)
    obs, qs = observation_hitting_the_zeros(model, np.random.default_rng(4))
    pA = legacy_learning.update_obs_likelihood_dirichlet_factorized(
        obj(model.pA), obj(model.A), obs, obj(qs), model.A_dependencies, lr=LEARNING_RATE
    )
    model.update_A(obs, qs, lr=LEARNING_RATE)
    assert model.A[0][(0,) * model.A[0].ndim] == 0.0
    for ours, theirs in zip(model.pA + model.A, list(pA) + list(legacy_utils.norm_dist_obj_arr(pA))):
        np.testing.assert_allclose(ours, theirs, atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_coupled"])
def test_update_B_matches_pymdp_jax_without_masking(pymdp_jax, case):
    model = POMDP(**with_structural_zeros(case, seed=5), conventions=PYMDP_JAX)
    rng = np.random.default_rng(6)
    qs, qs_prev = random_beliefs(rng, model.num_states), random_beliefs(rng, model.num_states)
    action = np.zeros(model.num_factors, dtype=int)
    jnp = pymdp_jax.jnp
    joint = [[jnp.asarray(qs[f][None])] + [jnp.asarray(qs_prev[d][None]) for d in deps] for f, deps in enumerate(model.B_dependencies)]
    pB, B = pymdp_jax.learning.update_state_transition_dirichlet(
        [jnp.asarray(p) for p in model.pB],
        [jnp.asarray(b) for b in model.B],
        joint,
        jnp.asarray(action[None]),
        num_controls=model.num_controls,
        lr=LEARNING_RATE,
    )
    model.update_B(qs, qs_prev, action, lr=LEARNING_RATE)
    assert model.B[0][(0,) * model.B[0].ndim] > 0.0
    for ours, theirs in zip(model.pB + model.B, list(pB) + list(B)):
        np.testing.assert_allclose(ours, np.asarray(theirs), atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_coupled"])
def test_update_B_matches_legacy_keeping_structural_zeros(case):
    model = POMDP(**with_structural_zeros(case, seed=7), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(8)
    qs, qs_prev = random_beliefs(rng, model.num_states), random_beliefs(rng, model.num_states)
    action = np.zeros(model.num_factors, dtype=int)
    pB = legacy_learning.update_state_likelihood_dirichlet_interactions(
        obj(model.pB), obj(model.B), action, obj(qs), obj(qs_prev), model.B_dependencies, lr=LEARNING_RATE
    )
    model.update_B(qs, qs_prev, action, lr=LEARNING_RATE)
    assert model.B[0][(0,) * model.B[0].ndim] == 0.0
    for ours, theirs in zip(model.pB + model.B, list(pB) + list(legacy_utils.norm_dist_obj_arr(pB))):
        np.testing.assert_allclose(ours, theirs, atol=TOLERANCE, rtol=0)


def test_update_D_matches_legacy_keeping_zero_counts():
    # JAX pymdp 1.0 has no D learning; legacy masks the states whose pD is 0.
    kwargs = random_model("two_factors_coupled", seed=9, counts=True)
    kwargs["pD"][0][1] = 0.0
    kwargs.pop("D")
    model = POMDP(**kwargs, conventions=PYMDP_LEGACY)
    qs = random_beliefs(np.random.default_rng(10), model.num_states)
    pD = legacy_learning.update_state_prior_dirichlet(obj(model.pD), obj(qs), lr=LEARNING_RATE)
    model.update_D(qs, lr=LEARNING_RATE)
    assert model.D[0][1] == 0.0
    for ours, theirs in zip(model.pD + model.D, list(pD) + list(legacy_utils.norm_dist_obj_arr(pD))):
        np.testing.assert_allclose(ours, theirs, atol=TOLERANCE, rtol=0)
