"""The paper's policy set and its prefix-shared evaluation, against a per-policy loop."""

import numpy as np
import pytest

from aifgraph.planners import PolicySetPlanner, PrefixTree, corner_policies, policy_neg_efe
from toy_planning_models import REVERSE, STAY, loop_neg_efe, random_model

def test_the_paper_set_has_4_L_squared_plus_one_distinct_policies():
    for length in (1, 3, 6):
        policies = corner_policies(length)
        assert policies.shape == (4 * length**2 + 1, length)
        assert len({tuple(p) for p in policies}) == len(policies)


def test_the_paper_set_has_no_useless_sequences_and_at_most_one_turn():
    for policy in corner_policies(6):
        moves = [a for a in policy if a != STAY]
        assert list(policy[: len(moves)]) == moves  # STAY only pads
        assert all(b != REVERSE[a] for a, b in zip(moves, moves[1:]))
        assert sum(a != b for a, b in zip(moves, moves[1:])) <= 1


def test_prefix_tree_nodes_are_the_distinct_prefixes():
    policies = corner_policies(6)
    tree = PrefixTree.from_policies(policies)
    for t in range(6):
        assert tree.actions[t].size == len({tuple(p[: t + 1]) for p in policies})
        np.testing.assert_array_equal(tree.actions[t][tree.nodes[t]], policies[:, t])


def test_shared_prefix_evaluation_equals_the_per_policy_loop():
    model, rng = random_model(0)
    belief = rng.dirichlet(np.ones(6))
    policies = corner_policies(6)
    expected = loop_neg_efe(model, belief, policies)
    np.testing.assert_allclose(policy_neg_efe(model, belief, PrefixTree.from_policies(policies)), expected,
                               rtol=0, atol=1e-12)


def test_the_planner_only_chooses_allowed_actions():
    model, rng = random_model(1)
    belief = rng.dirichlet(np.ones(6))
    allowed = np.array([False, True, False, False, True])
    planner = PolicySetPlanner.room_corners()
    for seed in range(20):
        plan = planner.plan(model, belief, allowed, np.random.default_rng(seed))
        assert allowed[plan.action]
        assert plan.action_probabilities[~allowed].sum() == 0


def test_the_same_generator_seed_gives_the_same_action():
    model, rng = random_model(2)
    belief = rng.dirichlet(np.ones(6))
    planner = PolicySetPlanner.room_corners(alpha=1.0)
    allowed = np.ones(5, dtype=bool)
    first = [planner.plan(model, belief, allowed, np.random.default_rng(7)).action for _ in range(5)]
    assert len(set(first)) == 1


@pytest.mark.parametrize("belief, allowed, match", [
    (np.ones(5) / 5, np.ones(5, dtype=bool), "shape"),
    (np.full(6, 0.5), np.ones(5, dtype=bool), "sum to 1"),
    (np.ones(6) / 6, np.zeros(5, dtype=bool), "at least one"),
])
def test_bad_plan_inputs_are_refused(belief, allowed, match):
    model, _ = random_model(3)
    with pytest.raises(ValueError, match=match):
        PolicySetPlanner.room_corners().plan(model, belief, allowed, np.random.default_rng(0))


def test_the_planner_has_no_default_policy_set():
    with pytest.raises(TypeError, match="policies"):
        PolicySetPlanner()
    with pytest.raises(TypeError, match="room_corners"):
        PolicySetPlanner(None)


def test_room_corners_is_the_paper_set():
    np.testing.assert_array_equal(PolicySetPlanner.room_corners(4).policies, corner_policies(4))


def test_pymdp_shaped_policies_of_one_factor_score_as_their_sequences():
    model, rng = random_model(4)
    belief = rng.dirichlet(np.ones(6))
    sequences = corner_policies(3)
    pymdp_shaped = PolicySetPlanner(sequences[:, :, None]).neg_efe(model, belief)
    np.testing.assert_array_equal(pymdp_shaped, PolicySetPlanner(sequences).neg_efe(model, belief))


@pytest.mark.parametrize("policies, error, match", [
    (np.zeros((4,), dtype=int), ValueError, "shape"),
    (np.zeros((0, 3), dtype=int), ValueError, "shape"),
    (np.full((2, 3), -1), ValueError, ">= 0"),
    (np.zeros((2, 3)), TypeError, "integer"),
])
def test_bad_policy_sets_are_refused_where_they_enter(policies, error, match):
    with pytest.raises(error, match=match):
        PolicySetPlanner(policies)


def test_policies_of_several_factors_need_a_model_of_as_many_factors():
    model, rng = random_model(5)
    planner = PolicySetPlanner(np.zeros((4, 2, 2), dtype=int))
    with pytest.raises(ValueError, match="2 factors per step"):
        planner.plan(model, rng.dirichlet(np.ones(6)), np.ones(5, dtype=bool), np.random.default_rng(0))
