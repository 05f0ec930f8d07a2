"""The planners on any POMDP through the protocol adapter: the same numbers as the POMDP's own ``neg_efe``,
with one factor or several (side by side, never flattened into joint states)."""

import numpy as np
import pytest

from aifgraph.models.pomdp import PYMDP_JAX, PYMDP_LEGACY, POMDP, construct_policies
from aifgraph.models.pomdp.planning_model import POMDPPlanningModel
from aifgraph.planners import PlanningModel, PolicySetPlanner, TreeSearchPlanner, corner_policies

STAY = 4


def random_pomdp(seed, num_states=6, with_stay=True, conventions=PYMDP_JAX, pA=False):
    """One state factor, 5 actions (the last the identity when ``with_stay``), two modalities."""
    rng = np.random.default_rng(seed)
    B = rng.dirichlet(np.ones(num_states) * 0.4, size=(num_states, 5)).transpose(2, 0, 1)
    if with_stay:
        B[:, :, STAY] = np.eye(num_states)
    A = [rng.dirichlet(np.ones(k), size=num_states).T for k in (3, 4)]
    C = [rng.normal(size=a.shape[0]) for a in A]
    counts = [rng.uniform(0.2, 3.0, size=a.shape) for a in A] if pA else None
    return POMDP(A, [B], C=C, pA=counts, conventions=conventions), rng


@pytest.mark.parametrize("conventions", [PYMDP_JAX, PYMDP_LEGACY], ids=["jax", "legacy"])
@pytest.mark.parametrize("flags", [
    {"use_utility": True, "use_states_info_gain": True},
    {"use_utility": False, "use_states_info_gain": True, "states_info_gain": "joint"},
    {"use_utility": True, "use_states_info_gain": False, "use_param_info_gain": True},
], ids=["utility+per-modality", "joint-info-gain", "utility+novelty"])
def test_the_policy_set_planner_gives_the_pomdps_own_neg_efe(conventions, flags):
    pomdp, rng = random_pomdp(0, conventions=conventions, pA=flags.get("use_param_info_gain", False))
    model = POMDPPlanningModel(pomdp, **flags)
    belief = rng.dirichlet(np.ones(6))
    policies = corner_policies(4)
    ours = PolicySetPlanner(policies).neg_efe(model, belief)
    expected = pomdp.neg_efe([belief], policies[:, :, None], **flags)
    np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-12)


def test_the_tree_search_scores_what_the_pomdp_scores_for_the_sequences_it_returns():
    pomdp, rng = random_pomdp(1)
    model = POMDPPlanningModel(pomdp)
    belief = rng.dirichlet(np.ones(6))
    neg_efe, _, sequences, _ = TreeSearchPlanner(depth=3, node_budget=10_000, prune_margin=1e9,
                                                 blocked_tolerance=0.0).search(model, belief, np.ones(5, bool))
    expected = pomdp.neg_efe([belief], sequences[:, :, None])
    np.testing.assert_allclose(neg_efe, expected, rtol=0, atol=1e-12)


def test_without_a_stay_identity_the_tree_scores_full_depth_sequences():
    pomdp, rng = random_pomdp(2, with_stay=False)
    model = POMDPPlanningModel(pomdp)
    assert model.stay_action is None
    belief = rng.dirichlet(np.ones(6))
    neg_efe, _, sequences, _ = TreeSearchPlanner(depth=2, node_budget=10_000, prune_margin=1e9).search(
        model, belief, np.ones(5, bool))
    assert sequences.shape == (25, 2)
    np.testing.assert_allclose(neg_efe, pomdp.neg_efe([belief], sequences[:, :, None]), atol=1e-12)


def test_the_adapter_states_the_protocol():
    model = POMDPPlanningModel(random_pomdp(3)[0])
    assert isinstance(model, PlanningModel)
    assert (model.num_states, model.num_actions, model.stay_action) == (6, 5, STAY)
    assert model.reverse_actions == (-1,) * 5


def test_a_plan_on_the_pomdp_chooses_an_allowed_action():
    pomdp, rng = random_pomdp(4)
    allowed = np.array([True, False, True, False, True])
    plan = PolicySetPlanner(corner_policies(3)).plan(POMDPPlanningModel(pomdp), rng.dirichlet(np.ones(6)), allowed,
                                                     np.random.default_rng(0))
    assert allowed[plan.action]


def coupled_pomdp(seed):
    """Two factors, the second's transition depending on the first (B_dependencies [[0], [1, 0]]), a
    modality reading both; action 2 of factor 0 and action 1 of factor 1 are identities (the joint STAY)."""
    rng = np.random.default_rng(seed)
    conditional = lambda *shape: (lambda x: x / x.sum(axis=0))(rng.uniform(0.05, 1.0, size=shape))  # noqa: E731
    B0 = conditional(3, 3, 3)
    B0[:, :, 2] = np.eye(3)
    B1 = conditional(2, 2, 3, 2)
    B1[:, :, :, 1] = np.eye(2)[:, :, None]
    A = [conditional(3, 3), conditional(4, 3, 2)]
    return POMDP(A, [B0, B1], C=[rng.normal(size=3), rng.normal(size=4)], A_dependencies=[[0], [0, 1]],
                 B_dependencies=[[0], [1, 0]]), rng


def test_several_factors_are_seen_side_by_side_with_joint_actions():
    pomdp, _ = coupled_pomdp(5)
    model = POMDPPlanningModel(pomdp)
    assert (model.factor_sizes, model.num_states, model.num_actions) == ((3, 2), 5, 6)
    assert model.stay_action == model.action_index([2, 1]) == 5
    np.testing.assert_array_equal(model.factor_actions(np.arange(6)), [[0, 0], [0, 1], [1, 0], [1, 1], [2, 0], [2, 1]])


def test_the_policy_set_planner_scores_pymdp_policies_of_two_coupled_factors_as_the_pomdp():
    pomdp, rng = coupled_pomdp(6)
    belief = [rng.dirichlet(np.ones(3)), rng.dirichlet(np.ones(2))]
    policies = construct_policies(pomdp.num_controls, 2)
    ours = PolicySetPlanner(policies).neg_efe(POMDPPlanningModel(pomdp), np.concatenate(belief))
    np.testing.assert_allclose(ours, pomdp.neg_efe(belief, policies), rtol=0, atol=1e-12)


def test_the_tree_search_scores_two_coupled_factors_as_the_pomdp():
    pomdp, rng = coupled_pomdp(7)
    model = POMDPPlanningModel(pomdp)
    belief = [rng.dirichlet(np.ones(3)), rng.dirichlet(np.ones(2))]
    neg_efe, _, sequences, _ = TreeSearchPlanner(depth=3, node_budget=10_000, prune_margin=1e9,
                                                 blocked_tolerance=0.0).search(model, np.concatenate(belief),
                                                                               np.ones(6, bool))
    assert sequences.shape[0] > 1 + 5 * 5  # every move sequence (no reverses stated), STAY-padded
    np.testing.assert_allclose(neg_efe, pomdp.neg_efe(belief, model.factor_actions(sequences)), rtol=0, atol=1e-12)


def test_a_belief_of_several_factors_must_have_each_block_normalised():
    pomdp, _ = coupled_pomdp(9)
    with pytest.raises(ValueError, match="each factor's block"):
        PolicySetPlanner(construct_policies(pomdp.num_controls, 1)).plan(
            POMDPPlanningModel(pomdp), np.full(5, 0.2), np.ones(6, bool), np.random.default_rng(0))


@pytest.mark.parametrize("make, flags, match", [
    (lambda: POMDP([np.eye(2)], [np.stack([np.eye(2)] * 2, -1)], C=[np.zeros((3, 2))]), {}, "varies"),
    (lambda: POMDP([np.eye(2)], [np.stack([np.eye(2)] * 2, -1)], pB=[np.ones((2, 2, 2))]),
     {"use_param_info_gain": True}, "pB novelty"),
])
def test_what_the_protocol_cannot_score_is_refused(make, flags, match):
    with pytest.raises(ValueError, match=match):
        POMDPPlanningModel(make(), **flags)
