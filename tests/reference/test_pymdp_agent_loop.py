"""The perception-action loop of :class:`models.pomdp.Agent` against pymdp JAX's own loop.

pymdp's ``rollout`` runs its JAX ``Agent`` in pymdp's T-maze (``pymdp.envs.TMaze``: location and reward
condition factors, location, reward and cue modalities, 5^3 policies of 3 steps) for a batch of 20
trials with one seed; :meth:`Agent.like_pymdp_jax`, built from the same keyword arguments, is then fed
each trial's observations and must choose pymdp's action at every step. Both choose deterministically
(the JAX Agent's default), so equal actions mean equal argmaxes of ``q(pi)`` at every step.

:meth:`Agent.like_pymdp_legacy` is run beside ``pymdp.legacy.agent.Agent`` step by step (beliefs,
``neg_efe``, learnt ``pA`` and actions, to 1e-8).
"""

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, PYMDP_LEGACY, Agent

from reference_models import random_model

TRIALS = 20
STEPS = 6
POLICY_LEN = 3
REWARD, PUNISHMENT = 3.0, -3.0


@pytest.fixture(scope="module")
def tmaze_rollout(pymdp_jax):
    """The T-maze's arrays and pymdp's rollout of them: ``(kwargs, observations (M, TRIALS, STEPS + 1), actions)``."""
    pytest.importorskip("pymdp.envs")
    from pymdp.envs import TMaze, rollout

    jnp = pymdp_jax.jnp
    env = TMaze(reward_probability=0.9, cue_validity=0.95)
    A = [np.asarray(a) for a in env.A]
    C = [np.zeros(a.shape[0]) for a in A]
    C[1] = np.array([0.0, REWARD, PUNISHMENT])  # reward modality: [no outcome, reward, punishment]
    kwargs = dict(A=A, B=[np.asarray(b) for b in env.B], C=C, D=[np.asarray(d) for d in env.D],
                  A_dependencies=env.A_dependencies, B_dependencies=env.B_dependencies)
    arrays = {k: [jnp.asarray(x) for x in v] if k in ("A", "B", "C", "D") else v for k, v in kwargs.items()}
    agent = pymdp_jax.agent.Agent(**arrays, policy_len=POLICY_LEN, batch_size=TRIALS)
    # under float64 the rollout's first action must be int64 like the agent's later ones
    start = {"action": -jnp.ones((TRIALS, len(env.B)), dtype=jnp.int64)}
    _, info = rollout(agent, env, STEPS, pymdp_jax.jax.random.PRNGKey(0), initial_carry=start)
    observations = np.stack([np.asarray(o)[:, :, 0] for o in info["observation"]]).astype(np.int64)
    return kwargs, observations, np.asarray(info["action"])


# pymdp's TMaze emits float observations that its own Agent one-hot encodes (its warning, not ours)
@pytest.mark.filterwarnings("ignore:jax.nn.one_hot input should be integer-typed:DeprecationWarning")
def test_like_pymdp_jax_takes_the_jax_agents_action_on_every_step_of_the_tmaze(tmaze_rollout):
    kwargs, observations, actions = tmaze_rollout
    agent = Agent.like_pymdp_jax(**kwargs, policy_len=POLICY_LEN)
    differing = []
    for trial in range(TRIALS):
        agent.reset()
        for t in range(STEPS + 1):
            action = agent.step(observations[:, trial, t].tolist())
            if not np.array_equal(action, actions[trial, t]):
                differing.append((trial, t, action.tolist(), actions[trial, t].tolist()))
    assert differing == []


def test_the_tmaze_trials_are_not_all_alike(tmaze_rollout):
    # The comparison above means something only if the trials differ: both arms are chosen.
    _, _, actions = tmaze_rollout
    arms = set(actions[:, :, 0].ravel().tolist()) & {1, 2}
    assert arms == {1, 2}


def test_like_pymdp_legacy_follows_the_legacy_agent_step_by_step_while_learning_one_modality():
    # One factor (fixed-point iteration is exact, so legacy's early stop does not matter); the legacy
    # script's order: infer_states, infer_policies, update_A, sample_action.
    from pymdp.legacy.agent import Agent as LegacyAgent

    kwargs = random_model("one_factor_two_modalities", seed=30, counts=True)
    model = POMDP(**kwargs, conventions=PYMDP_LEGACY)
    theirs = LegacyAgent(**model.to_pymdp("legacy"), policy_len=2, modalities_to_learn=[1])
    ours = Agent.like_pymdp_legacy(**model.to_pymdp("legacy"), policy_len=2, learn_A=True, modalities_to_learn=[1])
    rng = np.random.default_rng(31)
    for _ in range(8):
        obs = [int(rng.integers(n)) for n in model.num_obs]
        theirs.infer_states(obs)
        q_pi, neg_efe = theirs.infer_policies()
        theirs.update_A(obs)
        action = theirs.sample_action()
        np.testing.assert_array_equal(ours.step(obs), action.astype(np.int64))
        np.testing.assert_allclose(ours.qs[0], theirs.qs[0], atol=1e-8, rtol=0)
        np.testing.assert_allclose(ours.neg_efe, neg_efe, atol=1e-8, rtol=0)
        for m in range(model.num_modalities):
            np.testing.assert_allclose(ours.model.pA[m], theirs.pA[m], atol=1e-8, rtol=0)


def test_like_pymdp_legacy_starts_from_the_normalised_counts_as_the_legacy_agent_does():
    # Legacy's reset() replaces A and B by pA and pB normalised; counts not proportional to A and B
    # make the difference visible in the first belief and the first neg_efe.
    from pymdp.legacy.agent import Agent as LegacyAgent

    model = POMDP(**random_model("one_factor_two_modalities", seed=32), conventions=PYMDP_LEGACY)
    arrays = model.to_pymdp("legacy")
    rng = np.random.default_rng(33)
    arrays["pA"] = [4.0 * a + rng.uniform(0.1, 2.0, size=a.shape) for a in arrays["A"]]
    arrays["pB"] = [4.0 * b + rng.uniform(0.1, 2.0, size=b.shape) for b in arrays["B"]]
    theirs = LegacyAgent(**arrays, policy_len=2)
    ours = Agent.like_pymdp_legacy(**arrays, policy_len=2)
    for m in range(model.num_modalities):
        assert np.abs(theirs.A[m] - arrays["A"][m]).max() > 1e-2  # the counts really differ from A
        np.testing.assert_allclose(ours.model.A[m], theirs.A[m], atol=1e-12, rtol=0)
    np.testing.assert_allclose(ours.model.B[0], theirs.B[0], atol=1e-12, rtol=0)
    obs = [int(rng.integers(n)) for n in model.num_obs]
    theirs.infer_states(obs)
    _, neg_efe = theirs.infer_policies()
    ours.step(obs)
    np.testing.assert_allclose(ours.qs[0], theirs.qs[0], atol=1e-8, rtol=0)
    np.testing.assert_allclose(ours.neg_efe, neg_efe, atol=1e-8, rtol=0)


def test_like_pymdp_legacy_refuses_counts_with_a_zero_column():
    model = POMDP(**random_model("one_factor_two_modalities", seed=34), conventions=PYMDP_LEGACY)
    arrays = model.to_pymdp("legacy")
    arrays["pA"] = [np.zeros_like(a) for a in arrays["A"]]
    with pytest.raises(ValueError, match=r"pA\[0\]"):
        Agent.like_pymdp_legacy(**arrays)
