"""The agent's inference and planning numbers against the dense POMDP and pymdp on the same snapshot.

The snapshot: our agent (`IMPROVED`) after a few steps in the 3x3 world, exported dense (``A = [A_o, A_p]``,
``B``, the belief). pymdp legacy's ``spm_MDP_G`` drops hidden states below ``exp(-16)`` and adds
``exp(-16)`` inside its logs, so its information gain differs from the exact one by ~1e-7 per step: the
tolerance 1e-5 on a sum of six steps allows for that and nothing more.
"""

from dataclasses import replace

import numpy as np
import pytest
from pymdp.legacy import control, inference, utils

from aifgraph.envs.named_worlds import named_world
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED
from aifgraph.models.navigation.model import MOVES
from aifgraph.models.navigation.planning import ScoreTerms, local_view
from aifgraph.models.pomdp import PYMDP_LEGACY, POMDP
from aifgraph.planners import corner_policies, policy_neg_efe, PrefixTree

PYMDP_LOG_TOLERANCE = 1e-5


def snapshot(steps=4, seed=0, unlearnt_moves="self-loop"):
    """The agent after ``steps`` steps on grid_3x3 from (0, 0). With ``unlearnt_moves="self-loop"`` the
    planner's view holds the model's own ``B_s``, so it can be compared with a POMDP built from it."""
    world = named_world("grid_3x3")
    # the policies plan every step (seek_frontier off), so the snapshot is of the path they take
    agent = NavigationAgent(replace(IMPROVED, unlearnt_moves=unlearnt_moves, seek_frontier=False), seed=seed)
    cell = (0, 0)
    for _ in range(steps):
        cell = world.move(cell, agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)}))
    model = agent.model
    return agent, [model.A_o.table.copy(), model.pose_tensor()], model.transition_tensor()


def soft_belief(n):
    """A spread belief, so that information gain is not trivially zero at the first step."""
    q = np.zeros(n)
    q[:3] = [0.6, 0.3, 0.1]
    return q


def test_planner_neg_efe_equals_the_dense_pomdp_and_pymdp_legacy():
    agent, A, B = snapshot()
    q = soft_belief(B.shape[0])
    view, states = local_view(agent.model, q, 6, ScoreTerms(info_gain=True))
    policies = corner_policies(6)
    ours = policy_neg_efe(view, q[states], PrefixTree.from_policies(policies))

    pomdp = POMDP(A, [B], conventions=PYMDP_LEGACY)
    dense = pomdp.neg_efe([q], policies[:, :, None], use_utility=False, states_info_gain="joint")
    np.testing.assert_allclose(ours, dense, atol=PYMDP_LOG_TOLERANCE)

    _, legacy = control.update_posterior_policies(
        utils.obj_array_from_list([q]), utils.obj_array_from_list(A), utils.obj_array_from_list([B]),
        utils.obj_array_from_list([np.zeros(a.shape[0]) for a in A]), list(policies[:, :, None]),
        use_utility=False, use_states_info_gain=True)
    np.testing.assert_allclose(ours, legacy, atol=PYMDP_LOG_TOLERANCE)


def test_with_uniform_unlearnt_moves_the_planner_scores_b_with_those_columns_uniform_over_its_view():
    """``unlearnt_moves="uniform"``: every move column of ``B_s`` that holds only the ``transition_prior``
    self-loop is, for the planner, uniform over the states of its view; the rest is ``B_s`` as it is."""
    agent, A, B = snapshot(unlearnt_moves="uniform")
    model = agent.model
    q = soft_belief(B.shape[0])
    view, states = local_view(model, q, 6, ScoreTerms(info_gain=True))
    expected = B[np.ix_(states, states, np.arange(B.shape[2]))].copy()
    prior = model.config.transition_prior
    unlearnt = 0
    for i, s in enumerate(states):
        for a in MOVES:
            filled = model.B.rows[s, a] >= 0
            if list(model.B.rows[s, a][filled]) == [s] and model.B.counts[s, a][filled].sum() == prior:
                expected[:, i, a] = 1.0 / states.size
                unlearnt += 1
    assert unlearnt > 0, "the snapshot must hold unlearnt moves for this check to mean anything"
    policies = corner_policies(6)
    ours = policy_neg_efe(view, q[states], PrefixTree.from_policies(policies))
    pomdp = POMDP([A[0][:, states], A[1][:, states]], [expected], conventions=PYMDP_LEGACY)
    dense = pomdp.neg_efe([q[states]], policies[:, :, None], use_utility=False, states_info_gain="joint")
    np.testing.assert_allclose(ours, dense, atol=PYMDP_LOG_TOLERANCE)


def test_fast_mutual_information_equals_the_general_joint_formula():
    agent, A, B = snapshot()
    q = soft_belief(B.shape[0])
    view, states = local_view(agent.model, q, 6, ScoreTerms(info_gain=True))
    assert view.poses_identify_states
    beliefs = np.random.default_rng(0).dirichlet(np.ones(states.size), size=10)
    joint = (view.A_o[:, None, :] * view.A_p[None, :, :]).reshape(-1, states.size)
    qop = beliefs @ joint.T
    ent = lambda p: -(np.where(p > 0, p * np.log(np.where(p > 0, p, 1)), 0)).sum(axis=-1)
    general = ent(qop) - beliefs @ ent(joint.T)
    np.testing.assert_allclose(view.info_gain(beliefs), general, atol=1e-12)


def test_utility_in_goal_mode_equals_pymdp_legacy():
    agent, A, B = snapshot()
    q = np.eye(B.shape[0])[0]
    C = np.zeros(A[0].shape[0])
    C[1] = 4.0
    view, states = local_view(agent.model, q, 6, ScoreTerms(info_gain=False, preferences=C))
    policies = corner_policies(6)
    ours = policy_neg_efe(view, q[states], PrefixTree.from_policies(policies))
    _, legacy = control.update_posterior_policies(
        utils.obj_array_from_list([q]), utils.obj_array_from_list([A[0]]), utils.obj_array_from_list([B]),
        utils.obj_array_from_list([C]), list(policies[:, :, None]), use_utility=True, use_states_info_gain=False)
    np.testing.assert_allclose(ours, legacy, atol=1e-9)


def test_fixed_point_posterior_equals_pymdp_legacy():
    agent, A, B = snapshot(steps=3)
    model = agent.model
    previous = agent.belief
    prior = B[:, :, 1] @ previous
    outcome, pose = 0, model.poses[1]
    ours = agent._infer(model.likelihood_of_colour(model.colours[outcome]), prior, pose)
    obs = [outcome, model.pose_index(pose)]
    legacy = inference.update_posterior_states(utils.obj_array_from_list(A), obs,
                                               prior=utils.obj_array_from_list([prior]))[0]
    legacy = np.where(legacy >= agent.config.support_floor, legacy, 0)
    np.testing.assert_allclose(ours, legacy / legacy.sum(), atol=1e-12)


def test_mmp_posterior_equals_the_dense_pomdp_on_the_window():
    world = named_world("grid_3x3")
    config = replace(IMPROVED, inference="mmp")
    agent = NavigationAgent(config, seed=3)
    cell = (1, 1)
    for _ in range(9):  # past the first window, so that the window starts after an action
        cell = world.move(cell, agent.step({"colour": world.colour(cell), "doors": world.open_moves(cell)}))
    model = agent.model
    steps = list(agent._history)
    start = np.pad(agent._window_prior[0], (0, model.num_states - agent._window_prior[0].size))
    prior = model.transition_tensor()[:, :, steps[0].action] @ start
    A = [model.A_o.table.copy(), model.pose_tensor()]
    pomdp = POMDP(A, [model.transition_tensor()], conventions=PYMDP_LEGACY)
    obs = [[model.colour_outcome(s.colour) for s in steps], [model.pose_index(s.pose) for s in steps]]
    actions = np.array([[s.action] for s in steps[1:]])
    dense = pomdp.infer_states(obs, prior=[prior], method="mmp", num_iter=config.mmp_iterations,
                               past_actions=actions, tau=config.mmp_tau)[0][-1]
    ours = agent._infer_window()
    np.testing.assert_allclose(ours, dense, atol=1e-9)
