"""The Agent's loop: each step is the model's own calls in pymdp JAX's order, with learning, the MMP
window, presets and planners as documented in :mod:`models.pomdp.agent`.

The references are the model's methods called by hand (what every user wrote before the Agent); they
share the model's arithmetic, so equality is exact.
"""

import numpy as np
import pytest

from aifgraph.models.pomdp import PYMDP_JAX, PYMDP_LEGACY, POMDP, Agent, POMDPPlanningModel, construct_policies
from aifgraph.planners import PolicySetPlanner, RandomPlanner

from pomdp_test_models import random_pomdp


def observations(model: POMDP, seed: int, steps: int) -> list[list[int]]:
    rng = np.random.default_rng(seed)
    return [[int(rng.integers(n)) for n in model.num_obs] for _ in range(steps)]


def test_a_step_is_prior_then_states_then_policies_then_action():
    model = random_pomdp(1)
    agent = Agent(model, policy_len=2, gamma=4.0)
    policies = construct_policies(model.num_controls, 2)
    qs, action = None, None
    for obs in observations(model, 2, 5):
        prior = model.D if action is None else model.predict_states(qs, action)
        qs = model.infer_states(obs, prior=prior, num_iter=16)
        q_pi, neg_efe = model.infer_policies(qs, policies, gamma=4.0)
        action = model.sample_action(q_pi, policies, mode="full")
        np.testing.assert_array_equal(agent.step(obs), action)
        for ours, theirs in zip(agent.qs, qs):
            np.testing.assert_array_equal(ours, theirs)
        np.testing.assert_array_equal(agent.q_pi, q_pi)
        np.testing.assert_array_equal(agent.neg_efe, neg_efe)
    assert agent.t == 5 and len(agent.actions) == 5


def test_reset_starts_again_from_D():
    model = random_pomdp(3)
    agent = Agent(model)
    obs = observations(model, 4, 3)
    first = [agent.step(o) for o in obs]
    agent.reset()
    assert agent.t == 0 and agent.actions == [] and agent.qs is None
    again = [agent.step(o) for o in obs]
    np.testing.assert_array_equal(np.array(first), np.array(again))


def test_learn_A_of_one_modality_leaves_the_others():
    model = random_pomdp(5, counts=True)
    reference = random_pomdp(5, counts=True)
    before = [p.copy() for p in model.pA]
    agent = Agent(model, learn_A=[2], lr_pA=0.5)
    obs = observations(model, 6, 1)[0]
    agent.step(obs)
    reference.update_A(obs, agent.qs, lr=0.5, modalities=[2])
    for m in (0, 1):
        np.testing.assert_array_equal(model.pA[m], before[m])
    np.testing.assert_allclose(model.pA[2], reference.pA[2], atol=1e-15, rtol=0)
    assert not np.allclose(model.pA[2], before[2])


def test_learn_B_waits_for_a_transition_then_learns_it():
    model = random_pomdp(7, counts=True)
    reference = random_pomdp(7, counts=True)
    agent = Agent(model, learn_B=[1])
    obs = observations(model, 8, 2)
    agent.step(obs[0])
    for ours, theirs in zip(model.pB, reference.pB):
        np.testing.assert_array_equal(ours, theirs)  # no transition yet
    qs_prev, action = agent.qs, agent.action
    agent.step(obs[1])
    reference.update_B(agent.qs, qs_prev, action, factors=[1])
    np.testing.assert_array_equal(model.pB[0], reference.pB[0])
    np.testing.assert_allclose(model.pB[1], reference.pB[1], atol=1e-15, rtol=0)


def test_learn_D_adds_the_trials_first_belief_at_reset():
    model = random_pomdp(9, counts=True)
    agent = Agent(model, learn_D=True, lr_pD=2.0)
    before = [p.copy() for p in model.pD]
    for obs in observations(model, 10, 3):
        agent.step(obs)
    first = agent._initial_belief
    agent.reset()
    for f in range(model.num_factors):
        np.testing.assert_allclose(model.pD[f], before[f] + 2.0 * first[f], atol=1e-15, rtol=0)


def test_learning_needs_counts():
    with pytest.raises(ValueError, match="pA"):
        Agent(random_pomdp(11), learn_A=True)
    with pytest.raises(ValueError, match="learn_B"):
        Agent(random_pomdp(11, counts=True), learn_B=[5])


def test_mmp_over_the_whole_trial_is_mmp_of_the_trial():
    model = random_pomdp(12)
    agent = Agent(model, inference_algo="mmp", num_iter=30)
    obs = observations(model, 13, 4)
    for o in obs:
        agent.step(o)
    window = [np.array(column) for column in zip(*obs)]
    expected = model.infer_states(window, method="mmp", num_iter=30, past_actions=np.array(agent.actions[:-1]))
    for ours, theirs in zip(agent.window_qs, expected):
        np.testing.assert_array_equal(ours, theirs)


def test_a_full_mmp_window_moves_its_prior_on():
    # Horizon 2: the window of step t is (t - 1, t), its prior B[a_{t-2}] q(s_{t-2}) from the window before.
    model = random_pomdp(14)
    agent = Agent(model, inference_algo="mmp", inference_horizon=2, num_iter=30)
    obs = observations(model, 15, 4)
    windows = []
    for o in obs:
        agent.step(o)
        windows.append(agent.window_qs)
    assert windows[0][0].shape[0] == 1 and windows[3][0].shape[0] == 2
    prior = model.predict_states([q[0] for q in windows[2]], agent.actions[1])
    sequences = [np.array(column) for column in zip(*obs[2:])]
    expected = model.infer_states(sequences, prior=prior, method="mmp", num_iter=30,
                                  past_actions=np.array(agent.actions[2:3]))
    for ours, theirs in zip(windows[3], expected):
        np.testing.assert_array_equal(ours, theirs)


def test_presets_have_each_pymdp_agents_defaults():
    jax = Agent.like_pymdp_jax(random_pomdp(16))
    legacy = Agent.like_pymdp_legacy(random_pomdp(16, conventions=PYMDP_LEGACY))
    assert (jax.gamma, jax.alpha, jax.sampling_mode, jax.num_iter, jax.inference_algo) == (1.0, 1.0, "full", 16, "fpi")
    assert (legacy.gamma, legacy.alpha, legacy.sampling_mode, legacy.num_iter) == (16.0, 16.0, "marginal", 10)
    assert jax.model.conventions == PYMDP_JAX and legacy.model.conventions == PYMDP_LEGACY
    assert jax.policies.shape[1] == legacy.policies.shape[1] == 1


def test_presets_build_the_model_from_pymdp_keywords():
    model = random_pomdp(17)
    agent = Agent.like_pymdp_jax(A=list(model.A), B=list(model.B), A_dependencies=model.A_dependencies,
                                 B_dependencies=model.B_dependencies, policy_len=2)
    # pymdp JAX's default C is uniform, 1 / num_obs
    for c, n in zip(agent.model.C, model.num_obs):
        np.testing.assert_allclose(c, np.full(n, 1.0 / n))
    legacy = Agent.like_pymdp_legacy(**model.to_pymdp("legacy"), inference_algo="VANILLA")
    assert legacy.model.conventions == PYMDP_LEGACY and legacy.inference_algo == "fpi"


def test_the_presets_read_a_square_time_varying_C_in_their_pymdps_layout():
    model = random_pomdp(28)
    square = np.arange(model.num_obs[0] ** 2, dtype=float).reshape(model.num_obs[0], model.num_obs[0])
    jax = model.to_pymdp("jax")
    jax["C"][0] = square  # (T, num_obs)
    legacy = model.to_pymdp("legacy")
    legacy["C"][0] = square  # (num_obs, T)
    np.testing.assert_array_equal(Agent.like_pymdp_jax(**jax).model.C[0], square)
    np.testing.assert_array_equal(Agent.like_pymdp_legacy(**legacy).model.C[0], square.T)


def test_the_jax_preset_takes_batch_size_1_as_one_agent_and_refuses_a_batch():
    model = random_pomdp(27)
    one = Agent.like_pymdp_jax(**model.to_pymdp(), batch_size=1)
    assert one.model.num_states == model.num_states
    with pytest.raises(ValueError, match=r"batch_size=4 is not supported yet"):
        Agent.like_pymdp_jax(**model.to_pymdp(), batch_size=4)


def test_presets_refuse_what_they_would_silently_change():
    with pytest.raises(ValueError, match="conventions"):
        Agent.like_pymdp_legacy(random_pomdp(18))
    with pytest.raises(ValueError, match="run_mmp_factorized"):
        Agent.like_pymdp_legacy(random_pomdp(18, conventions=PYMDP_LEGACY), inference_algo="MMP")
    with pytest.raises(ValueError, match="not both"):
        Agent.like_pymdp_jax(random_pomdp(18), A=[np.eye(2)])


def test_a_planner_chooses_the_action():
    model = random_pomdp(19, num_states=(4,), num_obs=(3,), num_controls=(3,), A_dependencies=((0,),),
                         B_dependencies=((0,),))
    policies = construct_policies(model.num_controls, 2)[:, :, 0]
    planner = PolicySetPlanner(policies, gamma=4.0, alpha=4.0)
    agent = Agent(model, planner=planner, rng=20, action_selection="stochastic")
    rng = np.random.default_rng(20)
    for obs in observations(model, 21, 3):
        prior = model.D if agent.action is None else model.predict_states(agent.qs, agent.action)
        qs = model.infer_states(obs, prior=prior)
        plan = planner.plan(POMDPPlanningModel(model), qs[0], np.ones(3, dtype=bool), rng)
        assert agent.step(obs).tolist() == [plan.action]
        np.testing.assert_array_equal(agent.plan.policy_posterior, plan.policy_posterior)


def test_a_step_refuses_a_boolean_observation():
    model = random_pomdp(26)
    with pytest.raises(TypeError, match="booleans"):
        Agent(model).step([True] * model.num_modalities)


def near_tie_corridor() -> POMDP:
    """Three cells (actions left, stay, right), starting in the middle; the right cell is preferred by 0.01."""
    B = np.zeros((3, 3, 3))
    for cell in range(3):
        for action, move in enumerate((-1, 0, 1)):
            B[min(max(cell + move, 0), 2), cell, action] = 1.0
    return POMDP(A=[np.eye(3)], B=[B], C=[np.array([1.0, 0.0, 1.01])], D=[np.eye(3)[1]])


def test_deterministic_selection_with_a_planner_takes_the_most_probable_action():
    model = near_tie_corridor()
    planner = PolicySetPlanner(construct_policies(model.num_controls, 1), gamma=1.0, alpha=1.0)
    for seed in range(20):  # the planner's own draw takes left (p = 0.42) or stay on half of these seeds
        agent = Agent(model, planner=planner, rng=seed)
        assert agent.step([1]).tolist() == [2]
        assert agent.plan.action == int(np.argmax(agent.plan.action_probabilities)) == 2


def test_stochastic_selection_with_a_planner_keeps_the_planners_draw():
    model = near_tie_corridor()
    planner = PolicySetPlanner(construct_policies(model.num_controls, 1), gamma=1.0, alpha=1.0)
    actions = {int(Agent(model, planner=planner, rng=seed, action_selection="stochastic").step([1])[0])
               for seed in range(20)}
    assert actions == {0, 1, 2}


def test_a_random_planner_needs_stochastic_selection():
    with pytest.raises(ValueError, match="action_selection='stochastic'"):
        Agent(near_tie_corridor(), planner=RandomPlanner(), rng=0)
    Agent(near_tie_corridor(), planner=RandomPlanner(), rng=0, action_selection="stochastic")


def test_bad_options_are_refused_by_name():
    model = random_pomdp(22)
    with pytest.raises(ValueError, match="rng"):
        Agent(model, action_selection="stochastic")
    with pytest.raises(ValueError, match="inference_algo"):
        Agent(model, inference_algo="vmp")
    with pytest.raises(ValueError, match="sampling_mode"):
        Agent(model, sampling_mode="joint")
    with pytest.raises(ValueError, match="infer_states"):
        Agent(model).infer_policies()


def test_a_planner_plans_on_two_factors_with_pymdp_policies():
    model = random_pomdp(23)  # two factors, factor 1's transition reads factor 0
    policies = construct_policies(model.num_controls, 2)
    agent = Agent(model, planner=PolicySetPlanner(policies, gamma=4.0, alpha=4.0), rng=24)
    for obs in observations(model, 25, 3):
        action = agent.step(obs)
        assert action.shape == (2,)
        scored = agent.planner.neg_efe(POMDPPlanningModel(model), np.concatenate(agent.qs))
        np.testing.assert_allclose(scored, model.neg_efe(agent.qs, policies), atol=1e-12, rtol=0)
