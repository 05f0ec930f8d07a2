"""The sophisticated-inference planner on POMDPs of one and two factors, against a brute-force recursion."""

import itertools

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, Agent
from aifgraph.models.pomdp.planning_model import POMDPPlanningModel
from aifgraph.planners import SophisticatedPlanner
from aifgraph.planners.sophisticated import branch_probabilities

from toy_planning_models import random_model


def conditional(rng, shape):
    x = rng.uniform(0.05, 1.0, size=shape)
    return x / x.sum(axis=0)


def two_factor_model(seed: int) -> POMDP:
    """Factor 1's transition reads factor 0; modality 1 reads both factors."""
    rng = np.random.default_rng(seed)
    A = [conditional(rng, (3, 3)), conditional(rng, (2, 3, 2))]
    B = [conditional(rng, (3, 3, 2)), conditional(rng, (2, 2, 3, 2))]
    return POMDP(A, B, C=[rng.normal(size=3), rng.normal(size=2)], A_dependencies=[[0], [0, 1]],
                 B_dependencies=[[0], [1, 0]])


def one_factor_model(seed: int) -> POMDP:
    rng = np.random.default_rng(seed)
    return POMDP([conditional(rng, (3, 4))], [conditional(rng, (4, 4, 3))], C=[rng.normal(size=3)])


def brute_force_value(model: POMDP, qs: list[np.ndarray], depth: int, gamma: float) -> tuple[float, np.ndarray]:
    """``V`` and ``Q`` of the full tree (no pruning), from the POMDP's own methods, over every joint
    action and every joint outcome with ``p(o) = prod_m q(o_m)``."""
    actions = list(itertools.product(*[range(u) for u in model.num_controls]))
    Q = np.zeros(len(actions))
    for i, a in enumerate(actions):
        predicted = model.predict_states(qs, np.array(a))
        Q[i] = model.score_beliefs(predicted)
        if depth > 1:
            qo = model.predict_obs(predicted)
            for o in itertools.product(*[range(n) for n in model.num_obs]):
                p = np.prod([qo[m][o[m]] for m in range(len(o))])
                posterior = model.infer_states(list(o), prior=predicted)
                Q[i] += p * brute_force_value(model, posterior, depth - 1, gamma)[0]
    q = np.exp(gamma * (Q - Q.max()))
    q /= q.sum()
    return float(q @ Q), Q


def unpruned(horizon: int, gamma: float = 1.0) -> SophisticatedPlanner:
    return SophisticatedPlanner(horizon=horizon, node_budget=10**6, max_branching=100, policy_prune_threshold=0.0,
                                observation_prune_threshold=0.0, entropy_stop_threshold=-1.0, gamma=gamma)


@pytest.mark.parametrize("make, horizon", [(one_factor_model, 1), (one_factor_model, 3), (two_factor_model, 2)])
@pytest.mark.parametrize("gamma", [1.0, 4.0])
def test_unpruned_tree_equals_the_brute_force_recursion(make, horizon, gamma):
    model = make(0)
    rng = np.random.default_rng(1)
    qs = [conditional(rng, (n,)) for n in model.num_states]
    value, Q = brute_force_value(model, qs, horizon, gamma)
    tree = unpruned(horizon, gamma).search(POMDPPlanningModel(model), np.concatenate(qs))
    assert tree.depth == horizon
    assert abs(tree.root.neg_efe - value) < 1e-12
    np.testing.assert_allclose(tree.root.action_values, Q, atol=1e-12, rtol=0)


def test_depth_one_is_the_one_step_policy_posterior():
    model = two_factor_model(3)
    qs = [np.full(n, 1.0 / n) for n in model.num_states]
    view = POMDPPlanningModel(model)
    tree = unpruned(1).search(view, np.concatenate(qs))
    policies = view.factor_actions(np.arange(view.num_actions))[:, None, :]
    q_pi, neg_efe = model.infer_policies(qs, policies, gamma=1.0)
    np.testing.assert_allclose(tree.root.action_values, neg_efe, atol=1e-12)
    np.testing.assert_allclose(tree.root.policy_posterior, q_pi, atol=1e-12)


def test_pruning_drops_unlikely_actions_and_their_subtrees():
    rng = np.random.default_rng(2)
    A = rng.dirichlet(np.full(3, 0.5), size=4).T  # peaked columns: some outcomes are unlikely
    model = POMDP([A], [conditional(rng, (4, 4, 3))], C=[3.0 * rng.normal(size=3)])
    view = POMDPPlanningModel(model)
    belief = np.array([0.7, 0.1, 0.1, 0.1])
    full = unpruned(3, gamma=8.0).search(view, belief)
    pruned = SophisticatedPlanner(horizon=3, gamma=8.0, entropy_stop_threshold=-1.0, policy_prune_threshold=0.2,
                                  observation_prune_threshold=0.3).search(view, belief)
    assert pruned.num_nodes < full.num_nodes
    dropped = [a for a, p in enumerate(pruned.root.children) if p is None]
    assert dropped and np.all(pruned.root.action_values[dropped] == -512.0)
    for policy in (p for p in pruned.root.children if p is not None):
        assert np.all(policy.probabilities > 0.3)


def test_the_budget_is_never_exceeded_and_a_too_small_one_is_refused():
    model = one_factor_model(4)
    view = POMDPPlanningModel(model)
    belief = np.full(4, 0.25)
    for budget in (20, 60, 200, 2000):
        tree = SophisticatedPlanner(horizon=4, node_budget=budget, entropy_stop_threshold=-1.0).search(view, belief)
        assert tree.num_nodes <= budget
    with pytest.raises(ValueError, match="node_budget=3"):
        SophisticatedPlanner(node_budget=3).search(view, belief)


def test_branch_probabilities_order_truncate_and_renormalise():
    combos, p = branch_probabilities([np.array([0.2, 0.5, 0.3]), np.array([0.6, 0.4])], top_k=2)
    assert combos.tolist() == [[1, 0], [1, 1], [2, 0], [2, 1]]
    np.testing.assert_allclose(p, [0.5 / 0.8 * 0.6, 0.5 / 0.8 * 0.4, 0.3 / 0.8 * 0.6, 0.3 / 0.8 * 0.4])


def test_the_agent_plans_with_it_on_two_factors():
    model = two_factor_model(5)
    planner = SophisticatedPlanner(horizon=2, alpha=16.0)
    agent = Agent(model, planner=planner, rng=0, num_iter=16)
    action = agent.step([0, 1])
    tree = planner.search(POMDPPlanningModel(model), np.concatenate(agent.qs))
    np.testing.assert_allclose(agent.plan.policy_posterior, tree.root.policy_posterior, atol=1e-12)
    assert action.shape == (2,) and agent.plan.num_nodes == tree.num_nodes


def test_a_model_without_observations_is_refused():
    model, _ = random_model(0)  # a PlanningModel that predicts no observations
    with pytest.raises(TypeError, match="ObservationModel"):
        SophisticatedPlanner(horizon=1).search(model, np.full(model.num_states, 1.0 / model.num_states))


@pytest.mark.parametrize("kwargs", [dict(horizon=0), dict(node_budget=0), dict(max_branching=0),
                                    dict(policy_prune_threshold=1.0), dict(observation_prune_threshold=-0.1),
                                    dict(prune_penalty=0.0), dict(gamma=np.inf), dict(top_k=0)])
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        SophisticatedPlanner(**kwargs)


def test_dead_ends_count_the_prune_penalty_and_the_passes_go_on():
    """20 equally likely outcomes: every branch is below 1/16, so every action is a dead end."""
    rng = np.random.default_rng(7)
    model = POMDP([np.full((20, 4), 1.0 / 20)], [conditional(rng, (4, 4, 3))])
    tree = SophisticatedPlanner(horizon=3).search(POMDPPlanningModel(model), np.full(4, 0.25))
    assert tree.depth == 3 and tree.num_nodes == 1 + 3
    np.testing.assert_array_equal(tree.root.action_values, -512.0)
    assert all(p is not None and p.children == [] for p in tree.root.children)
