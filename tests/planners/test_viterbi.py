"""The Viterbi (max-product) planner: hand-worked graphs, masks, pseudocount mass, the Plan it returns, bad input."""

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP
from aifgraph.models.pomdp.planning_model import POMDPPlanningModel
from aifgraph.planners import TransitionGraph, ViterbiPlanner

from viterbi_graphs import GraphModel

RNG = np.random.default_rng(0)


def line(n=4):
    """Action 0 moves i -> i + 1 (the last state stays), action 1 moves i -> i - 1 (the first stays),
    action 2 stays everywhere."""
    graph = np.zeros((3, n, n))
    for i in range(n):
        graph[0, i, min(i + 1, n - 1)] = 1.0
        graph[1, i, max(i - 1, 0)] = 1.0
        graph[2, i, i] = 1.0
    return graph


def onehot(i, n=4):
    return np.eye(n)[i]


def test_a_hand_worked_line_is_walked_to_its_end():
    path = ViterbiPlanner([3]).path(GraphModel(line()), onehot(0))
    assert path.actions.tolist() == [0, 0, 0] and path.states.tolist() == [0, 1, 2, 3]


def test_the_shorter_path_wins_over_a_more_probable_longer_one():
    graph = np.zeros((2, 3, 3))
    graph[0, 0, 2], graph[0, 0, 0] = 0.1, 0.9  # 0 -> 2 directly, unlikely
    graph[1, 0, 1] = graph[1, 1, 2] = 1.0  # 0 -> 1 -> 2, certain
    path = ViterbiPlanner([2]).path(GraphModel(graph), onehot(0, 3))
    assert path.actions.tolist() == [0]


def test_among_paths_of_the_same_length_the_most_probable_wins():
    graph = np.zeros((2, 3, 3))
    graph[0, 0, 2], graph[0, 0, 1] = 0.25, 0.75
    graph[1, 0, 2], graph[1, 0, 0] = 0.5, 0.5
    assert ViterbiPlanner([2]).path(GraphModel(graph), onehot(0, 3)).actions.tolist() == [1]


def test_an_exact_tie_goes_to_the_lowest_action():
    graph = np.zeros((3, 2, 2))
    graph[1, 0, 1] = graph[2, 0, 1] = 1.0
    assert ViterbiPlanner([1]).path(GraphModel(graph), onehot(0, 2)).actions.tolist() == [1]


def test_a_target_already_believed_gives_an_empty_path():
    path = ViterbiPlanner([1, 3]).path(GraphModel(line()), np.array([0.0, 0.5, 0.5, 0.0]))
    assert path.actions.size == 0 and path.states.tolist() == [1]


def test_an_unreachable_target_gives_no_path():
    graph = line()
    graph[0, 1] = 0.0  # 1 -> 2 is gone
    graph[0, 1, 1] = 1.0
    assert ViterbiPlanner([3]).path(GraphModel(graph), onehot(0)) is None


def test_a_target_beyond_max_steps_gives_no_path():
    assert ViterbiPlanner([3], max_steps=2).path(GraphModel(line()), onehot(0)) is None
    assert ViterbiPlanner([3], max_steps=3).path(GraphModel(line()), onehot(0)) is not None


def test_a_path_through_a_pseudocount_only_transition_is_not_taken():
    learnt = line()
    full = 0.9 * learnt + 0.1 / 4  # the prior gives every transition some mass, 0 -> 3 included
    model = GraphModel(learnt, full)
    assert ViterbiPlanner([3]).path(model, onehot(0)).actions.size == 3
    assert ViterbiPlanner([3], pseudocount_free=False).path(model, onehot(0)).actions.size == 1


def test_the_first_step_never_takes_an_action_that_is_not_allowed():
    allowed = np.array([False, True, True])  # the move toward the target is closed at the first step
    path = ViterbiPlanner([3]).path(GraphModel(line()), onehot(1), allowed=allowed)
    assert path.actions[0] != 0
    assert path.actions.tolist() == [2, 0, 0]  # wait one step (action 2 stays), then along the line


def test_the_action_mask_holds_at_every_step():
    graph = line()
    graph[2, 0, 0], graph[2, 0, 3] = 0.0, 1.0  # action 2 jumps 0 -> 3
    mask = np.array([True, True, False])
    path = ViterbiPlanner([3], action_mask=mask).path(GraphModel(graph), onehot(0))
    assert 2 not in path.actions.tolist() and path.actions.size == 3


def test_without_targets_the_model_goal_states_are_the_targets():
    path = ViterbiPlanner().path(GraphModel(line(), goals=[2]), onehot(0))
    assert path.states[-1] == 2


def test_the_plan_takes_the_path_first_action_and_keeps_the_path():
    plan = ViterbiPlanner([3]).plan(GraphModel(line()), onehot(0), np.ones(3, bool), RNG)
    assert plan.action == 0 and plan.path.actions.tolist() == [0, 0, 0]
    np.testing.assert_array_equal(plan.action_probabilities, [1.0, 0.0, 0.0])
    assert np.isnan(plan.first_action_neg_efe).all() and plan.num_nodes == 3


def test_the_plan_stays_when_a_target_is_already_believed():
    plan = ViterbiPlanner([0]).plan(GraphModel(line(), stay_action=2), onehot(0), np.ones(3, bool), RNG)
    assert plan.action == 2


def test_the_plan_without_a_stay_and_without_a_path_draws_an_allowed_action():
    allowed = np.array([True, False, True])
    plan = ViterbiPlanner([3], max_steps=1).plan(GraphModel(line()), onehot(0), allowed, RNG)
    assert plan.path is None and allowed[plan.action]
    np.testing.assert_allclose(plan.action_probabilities, [0.5, 0.0, 0.5])


def test_a_pomdp_is_planned_on_its_B():
    B = np.transpose(line(), (2, 1, 0))  # B[next, prev, action]
    A = [np.eye(4)]
    model = POMDPPlanningModel(POMDP(A, [B]))
    assert isinstance(model, TransitionGraph) and model.stay_action == 2
    np.testing.assert_array_equal(model.transition_graph(), line())
    assert ViterbiPlanner([3]).plan(model, onehot(1), np.ones(3, bool), RNG).path.actions.tolist() == [0, 0]


@pytest.mark.parametrize("kwargs, message", [
    (dict(targets=[]), "targets"), (dict(targets=[-1]), "targets"), (dict(targets=[0.5]), "targets"),
    (dict(max_steps=-1), "max_steps"), (dict(action_mask=[1, 0, 1]), "action_mask"),
    (dict(action_mask=np.zeros(3, bool)), "action_mask"), (dict(ties="last"), "ties"),
])
def test_bad_configuration_raises(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ViterbiPlanner(**kwargs)


@pytest.mark.parametrize("belief, message", [
    (np.zeros(4), "belief"), (np.array([0.5, np.nan, 0.5, 0.0]), "belief"), (np.ones(3), "belief"),
    (np.array([-0.5, 1.5, 0.0, 0.0]), "belief"),
])
def test_a_bad_belief_raises(belief, message):
    with pytest.raises(ValueError, match=message):
        ViterbiPlanner([3]).path(GraphModel(line()), belief)


def test_out_of_range_targets_and_wrong_masks_raise_at_plan_time():
    with pytest.raises(ValueError, match="targets"):
        ViterbiPlanner([9]).path(GraphModel(line()), onehot(0))
    with pytest.raises(ValueError, match="action_mask"):
        ViterbiPlanner([3], action_mask=np.ones(2, bool)).path(GraphModel(line()), onehot(0))
    with pytest.raises(ValueError, match="allowed"):
        ViterbiPlanner([3]).path(GraphModel(line()), onehot(0), allowed=np.ones(2, bool))


def test_a_graph_of_the_wrong_shape_or_sign_raises():
    with pytest.raises(ValueError, match="transition_graph"):
        ViterbiPlanner([3]).path(GraphModel(line()[:, :, :3]), onehot(0))
    with pytest.raises(ValueError, match="transition_graph"):
        ViterbiPlanner([3]).path(GraphModel(-line()), onehot(0))


def test_random_ties_need_a_generator():
    with pytest.raises(TypeError, match="rng"):
        ViterbiPlanner([3], ties="random").path(GraphModel(line()), onehot(0))
