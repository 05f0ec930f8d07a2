"""State inference and free energy, number for number against both pymdp APIs.

Tolerance 1e-8 throughout (both sides float64; the floors of the two conventions differ by ~1e-16
relative on these matrices, which have no zero entries). Conventions that differ are handled, not
averaged away:

- legacy fixed-point iteration stops once the free energy moves by < 1e-3: compared at a fixed
  iteration count (``compute_vfe=False``), and its early stop is checked to land on one of our iterates;
- MMP is compared at convergence; legacy's ``run_mmp`` is the SPM-validated scheme, while the legacy
  Agent's ``run_mmp_factorized`` weighs the messages differently and has another fixed point. With a
  modality over two factors, ``run_mmp``'s likelihood message is SPM's ``ln E_q[P(o|s)]``
  (``Conventions.mmp_likelihood="log_expected"``), not JAX's ``E_q[ln P(o|s)]``.
"""

import contextlib
import dataclasses
import io

import numpy as np
import pytest
from pymdp.legacy import algos as legacy_algos
from pymdp.legacy import maths as legacy_maths
from pymdp.legacy import utils as legacy_utils

from aifgraph.models.pomdp import POMDP, PYMDP_JAX, PYMDP_LEGACY
from aifgraph.models.pomdp.inference import sequential_message_passing

from reference_models import conditional, random_beliefs, random_model

TOLERANCE = 1e-8


def onehot(index: int, size: int) -> np.ndarray:
    out = np.zeros(size)
    out[index] = 1.0
    return out


def obj(arrays) -> np.ndarray:
    return legacy_utils.obj_array_from_list([np.asarray(a) for a in arrays])


def legacy_markov_blanket(model: POMDP) -> dict:
    return {
        "A_factor_list": model.A_dependencies,
        "A_modality_list": [
            [m for m, deps in enumerate(model.A_dependencies) if f in deps] for f in range(model.num_factors)
        ],
    }


def draw_window(model: POMDP, rng: np.random.Generator, steps: int):
    obs = [rng.integers(0, o, size=steps) for o in model.num_obs]
    actions = np.stack([rng.integers(0, u, size=steps - 1) for u in model.num_controls], axis=1)
    return obs, actions


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_coupled", "two_factors_full"])
def test_fixed_point_iteration_matches_pymdp_jax(pymdp_jax, case):
    model = POMDP(**random_model(case, seed=1))
    rng = np.random.default_rng(2)
    obs = [int(rng.integers(o)) for o in model.num_obs]
    prior = random_beliefs(rng, model.num_states)
    ours = model.infer_states(obs, prior=prior, num_iter=16)
    theirs = pymdp_jax.algos.run_factorized_fpi(
        [pymdp_jax.jnp.asarray(a) for a in model.A],
        [onehot(o, n) for o, n in zip(obs, model.num_obs)],
        prior,
        model.A_dependencies,
        num_iter=16,
    )
    for q, r in zip(ours, theirs):
        np.testing.assert_allclose(q, np.asarray(r), atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("case", ["one_factor", "one_factor_two_modalities", "two_factors_coupled", "two_factors_full"])
def test_fixed_point_iteration_matches_legacy_at_a_fixed_iteration_count(case):
    model = POMDP(**random_model(case, seed=3), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(4)
    obs = [int(rng.integers(o)) for o in model.num_obs]
    prior = random_beliefs(rng, model.num_states)
    ours = model.infer_states(obs, prior=prior, num_iter=10)
    theirs = legacy_algos.run_vanilla_fpi_factorized(
        obj(model.A), obj([onehot(o, n) for o, n in zip(obs, model.num_obs)]), model.num_obs, model.num_states,
        legacy_markov_blanket(model), obj(prior), num_iter=10, compute_vfe=False,
    )
    for q, r in zip(ours, theirs):
        np.testing.assert_allclose(q, r, atol=TOLERANCE, rtol=0)


def test_legacy_early_stop_lands_on_one_of_our_iterates():
    # Legacy stops when the free energy moves by < 1e-3; whatever it returns must be our k-th iterate
    # for the k it stopped at (here it stops before its 10-iteration budget).
    model = POMDP(**random_model("two_factors_full", seed=5), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(6)
    obs = [int(rng.integers(o)) for o in model.num_obs]
    prior = random_beliefs(rng, model.num_states)
    theirs = legacy_algos.run_vanilla_fpi_factorized(
        obj(model.A), obj([onehot(o, n) for o, n in zip(obs, model.num_obs)]), model.num_obs, model.num_states,
        legacy_markov_blanket(model), obj(prior), num_iter=10,
    )
    distance = [
        max(np.abs(q - r).max() for q, r in zip(model.infer_states(obs, prior=prior, num_iter=k), theirs))
        for k in range(1, 11)
    ]
    stopped_at = int(np.argmin(distance)) + 1
    assert distance[stopped_at - 1] < TOLERANCE
    assert stopped_at < 10


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_coupled"])
def test_marginal_message_passing_matches_pymdp_jax_at_convergence(pymdp_jax, case):
    model = POMDP(**random_model(case, seed=7))
    rng = np.random.default_rng(8)
    obs, actions = draw_window(model, rng, steps=4)
    prior = random_beliefs(rng, model.num_states)
    ours = model.infer_states(obs, prior=prior, method="mmp", past_actions=actions, num_iter=2000, tolerance=1e-14)
    jnp = pymdp_jax.jnp
    theirs = pymdp_jax.inference.update_posterior_states(
        [jnp.asarray(a) for a in model.A],
        [jnp.asarray(b) for b in model.B],
        [jnp.asarray(np.eye(n)[o]) for o, n in zip(obs, model.num_obs)],
        jnp.asarray(actions),
        prior=[jnp.asarray(p) for p in prior],
        A_dependencies=model.A_dependencies,
        B_dependencies=model.B_dependencies,
        num_iter=400,
        method="mmp",
    )
    for q, r in zip(ours, theirs):
        np.testing.assert_allclose(q, np.asarray(r), atol=TOLERANCE, rtol=0)


def test_marginal_message_passing_matches_legacy_run_mmp_at_convergence():
    # Legacy run_mmp infers over the window plus the policy's future steps; with a one-step policy
    # the future step sends no message back, so the window's marginals are those of our MMP.
    model = POMDP(**random_model("one_factor_two_modalities", seed=9), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(10)
    obs, actions = draw_window(model, rng, steps=4)
    prior = random_beliefs(rng, model.num_states)
    ours = model.infer_states(obs, prior=prior, method="mmp", past_actions=actions, num_iter=2000, tolerance=1e-14)
    likelihood = legacy_maths.get_joint_likelihood_seq(
        obj(model.A), [obj([onehot(o[t], n) for o, n in zip(obs, model.num_obs)]) for t in range(4)], model.num_states
    )
    with contextlib.redirect_stdout(io.StringIO()):  # run_mmp prints on every inner step
        theirs, _ = legacy_algos.run_mmp(
            likelihood, obj(model.B), np.zeros((1, 1), dtype=int), prev_actions=actions, prior=obj(prior), num_iter=400
        )
    for t in range(4):
        np.testing.assert_allclose(ours[0][t], theirs[t][0], atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("iterations", [1, 6])
def test_sequential_message_passing_equals_legacy_run_mmp_sweep_for_sweep(iterations):
    """The authors' scheme: legacy run_mmp after a fixed number of sweeps (not at convergence), for several
    policies over the window's past actions plus their own future, marginals and free energy alike."""
    rng = np.random.default_rng(4)
    n, num_actions = 6, 5
    B = rng.random((n, n, num_actions))
    B /= B.sum(axis=0, keepdims=True)
    likelihood = rng.random((4, n))
    prior = random_beliefs(rng, [n])[0]
    past = rng.integers(0, num_actions, 3)
    policies = rng.integers(0, num_actions, (5, 6))
    ours, free_energy = sequential_message_passing(
        likelihood, B, np.hstack([np.tile(past, (5, 1)), policies]), prior, iterations, 0.25)
    for p, policy in enumerate(policies):
        with contextlib.redirect_stdout(io.StringIO()):  # run_mmp prints on every inner step
            theirs, F = legacy_algos.run_mmp(obj(list(likelihood)), obj([B]), policy[:, None], prev_actions=past[:, None],
                                             prior=obj([prior]), num_iter=iterations, grad_descent=True, tau=0.25)
        assert len(theirs) == ours.shape[1]
        for t in range(ours.shape[1]):
            np.testing.assert_allclose(ours[p, t], theirs[t][0], atol=1e-14, rtol=0)
        assert abs(free_energy[p] - F) < 1e-12


def test_legacy_agent_mmp_has_another_fixed_point():
    # The legacy Agent runs run_mmp_factorized, which halves the backward message once more and
    # stops messages two steps before the end: at convergence it disagrees with run_mmp (and us).
    model = POMDP(**random_model("one_factor_two_modalities", seed=9), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(10)
    obs, actions = draw_window(model, rng, steps=4)
    prior = random_beliefs(rng, model.num_states)
    ours = model.infer_states(obs, prior=prior, method="mmp", past_actions=actions, num_iter=2000, tolerance=1e-14)
    likelihood = legacy_maths.get_joint_likelihood_seq_by_modality(
        obj(model.A), [obj([onehot(o[t], n) for o, n in zip(obs, model.num_obs)]) for t in range(4)], model.num_states
    )
    with contextlib.redirect_stdout(io.StringIO()):
        theirs, _ = legacy_algos.run_mmp_factorized(
            likelihood, legacy_markov_blanket(model), obj(model.B), model.B_dependencies,
            np.zeros((1, 1), dtype=int), prev_actions=actions, prior=obj(prior), num_iter=400,
        )
    gap = max(np.abs(ours[0][t] - theirs[t][0]).max() for t in range(4))
    assert gap > 1e-3


@pytest.mark.parametrize("case", ["one_factor_two_modalities", "two_factors_coupled"])
def test_one_step_free_energy_matches_pymdp_jax(pymdp_jax, case):
    model = POMDP(**random_model(case, seed=11))
    rng = np.random.default_rng(12)
    obs = [int(rng.integers(o)) for o in model.num_obs]
    prior = random_beliefs(rng, model.num_states)
    qs = model.infer_states(obs, prior=prior)
    jnp = pymdp_jax.jnp
    _, theirs = pymdp_jax.maths.calc_vfe(
        [jnp.asarray(q) for q in qs],
        [jnp.asarray(p) for p in prior],
        obs=[jnp.asarray(onehot(o, n)) for o, n in zip(obs, model.num_obs)],
        A=[jnp.asarray(a) for a in model.A],
        A_dependencies=model.A_dependencies,
    )
    assert model.vfe(qs, obs, prior=prior) == pytest.approx(float(theirs), abs=TOLERANCE)


def test_window_free_energy_matches_pymdp_jax(pymdp_jax):
    model = POMDP(**random_model("two_factors_coupled", seed=13))
    rng = np.random.default_rng(14)
    obs, actions = draw_window(model, rng, steps=3)
    prior = random_beliefs(rng, model.num_states)
    qs = model.infer_states(obs, prior=prior, method="mmp", past_actions=actions, num_iter=50)
    jnp = pymdp_jax.jnp
    _, theirs = pymdp_jax.maths.calc_vfe(
        [jnp.asarray(q) for q in qs],
        [jnp.asarray(p) for p in prior],
        obs=[jnp.asarray(np.eye(n)[o]) for o, n in zip(obs, model.num_obs)],
        A=[jnp.asarray(a) for a in model.A],
        B=[jnp.asarray(b) for b in model.B],
        past_actions=jnp.asarray(actions),
        A_dependencies=model.A_dependencies,
        B_dependencies=model.B_dependencies,
    )
    value = model.vfe(qs, obs, prior=prior, past_actions=actions)
    assert value == pytest.approx(float(theirs), abs=TOLERANCE)


@pytest.mark.parametrize("case", ["one_factor", "two_factors_full"])
def test_one_step_free_energy_matches_legacy(case):
    model = POMDP(**random_model(case, seed=15), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(16)
    obs = [int(rng.integers(o)) for o in model.num_obs]
    prior = random_beliefs(rng, model.num_states)
    qs = model.infer_states(obs, prior=prior)
    log_likelihood = sum(
        np.log(a[o] + 1e-16) for a, o in zip(model.A, obs)  # legacy's joint log-likelihood (all factors)
    )
    theirs = legacy_maths.calc_free_energy(
        obj(qs), legacy_maths.spm_log_obj_array(obj(prior)), model.num_factors, likelihood=log_likelihood
    )
    assert model.vfe(qs, obs, prior=prior) == pytest.approx(float(np.squeeze(theirs)), abs=TOLERANCE)


def test_each_convention_matches_its_own_pymdp_where_the_log_floor_is_hit(pymdp_jax):
    # A zero in A[0][o] puts the log floor into the free energy: log(0 + 1e-16) for legacy, log(eps)
    # for JAX. Each convention matches its own pymdp and the two differ by far more than the
    # tolerance, which is why the convention is an option and not a tolerance.
    kwargs = random_model("one_factor", seed=17)
    kwargs["A"][0][0, 0] = 0.0
    kwargs["A"][0] /= kwargs["A"][0].sum(axis=0)
    obs, qs = [0], [np.full(4, 0.25)]
    prior = random_beliefs(np.random.default_rng(18), (4,))
    legacy_ours = POMDP(**kwargs, conventions=PYMDP_LEGACY).vfe(qs, obs, prior=prior)
    jax_ours = POMDP(**kwargs, conventions=PYMDP_JAX).vfe(qs, obs, prior=prior)
    legacy_theirs = legacy_maths.calc_free_energy(
        obj(qs), legacy_maths.spm_log_obj_array(obj(prior)), 1, likelihood=np.log(kwargs["A"][0][0] + 1e-16)
    )
    jnp = pymdp_jax.jnp
    _, jax_theirs = pymdp_jax.maths.calc_vfe(
        [jnp.asarray(q) for q in qs], [jnp.asarray(prior)], obs=[jnp.asarray(onehot(0, 3))], A=[jnp.asarray(kwargs["A"][0])]
    )
    assert legacy_ours == pytest.approx(float(np.squeeze(legacy_theirs)), abs=TOLERANCE)
    assert jax_ours == pytest.approx(float(jax_theirs), abs=TOLERANCE)
    assert abs(legacy_ours - jax_ours) > 0.1


def spm_two_factor_model(seed: int) -> dict:
    """Two factors with their own transitions (legacy run_mmp's assumption) and two modalities reading both."""
    rng = np.random.default_rng(seed)
    A = [conditional(rng, (3, 3, 2)), conditional(rng, (2, 3, 2))]
    B = [conditional(rng, (3, 3, 2)), conditional(rng, (2, 2, 2))]
    return dict(A=A, B=B, D=[conditional(rng, (3,)), conditional(rng, (2,))])


def legacy_run_mmp(model: POMDP, obs, actions, prior, steps: int):
    likelihood = legacy_maths.get_joint_likelihood_seq(
        obj(model.A), [obj([onehot(o[t], n) for o, n in zip(obs, model.num_obs)]) for t in range(steps)],
        model.num_states,
    )
    with contextlib.redirect_stdout(io.StringIO()):  # run_mmp prints on every inner step
        theirs, _ = legacy_algos.run_mmp(
            likelihood, obj(model.B), np.zeros((1, model.num_factors), dtype=int), prev_actions=actions,
            prior=obj(prior), num_iter=600,
        )
    return theirs


def test_spms_likelihood_message_gives_legacy_run_mmps_fixed_point_with_two_factors():
    conventions = dataclasses.replace(PYMDP_LEGACY, mmp_likelihood="log_expected")
    model = POMDP(**spm_two_factor_model(40), conventions=conventions)
    rng = np.random.default_rng(41)
    obs, actions = draw_window(model, rng, steps=4)
    prior = random_beliefs(rng, model.num_states)
    ours = model.infer_states(obs, prior=prior, method="mmp", past_actions=actions, num_iter=3000, tolerance=1e-14)
    theirs = legacy_run_mmp(model, obs, actions, prior, steps=4)
    for t in range(4):
        for f in range(model.num_factors):
            np.testing.assert_allclose(ours[f][t], theirs[t][f], atol=TOLERANCE, rtol=0)


def test_the_two_likelihood_messages_have_different_fixed_points_with_two_factors():
    # The claim of conventions.py: with a modality over two factors, E_q[ln A] (ours, JAX) is not SPM's.
    spm = POMDP(**spm_two_factor_model(40), conventions=dataclasses.replace(PYMDP_LEGACY, mmp_likelihood="log_expected"))
    jax = POMDP(**spm_two_factor_model(40), conventions=PYMDP_LEGACY)
    rng = np.random.default_rng(41)
    obs, actions = draw_window(spm, rng, steps=4)
    prior = random_beliefs(rng, spm.num_states)
    kwargs = dict(prior=prior, method="mmp", past_actions=actions, num_iter=3000, tolerance=1e-14)
    gap = max(np.abs(a - b).max() for a, b in zip(spm.infer_states(obs, **kwargs), jax.infer_states(obs, **kwargs)))
    assert gap > 1e-3
