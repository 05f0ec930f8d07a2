"""The Viterbi planner against brute-force enumeration of every action and state sequence up to a length."""

import numpy as np
import pytest

from aifgraph.planners import ViterbiPlanner

from viterbi_graphs import GraphModel, brute_force_paths, dyadic_belief_and_targets, dyadic_graph, path_score

MAX_STEPS = 5
SEEDS = range(40)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_path_is_the_shortest_most_probable_one_first_by_the_tie_key(seed):
    # dyadic probabilities: every product is exact, so the enumeration's ties are the planner's ties
    graph, (belief, targets) = dyadic_graph(seed), dyadic_belief_and_targets(seed)
    expected = brute_force_paths(graph, belief, targets, MAX_STEPS)
    path = ViterbiPlanner(targets, max_steps=MAX_STEPS).path(GraphModel(graph), belief)
    if expected is None:
        assert path is None
        return
    _, _, optimal = expected
    actions, states = optimal[0]
    assert path.actions.tolist() == list(actions) and path.states.tolist() == list(states)


@pytest.mark.parametrize("seed", SEEDS)
def test_with_masks_the_path_is_the_brute_force_one_over_the_allowed_actions(seed):
    rng = np.random.default_rng(seed)
    graph, (belief, targets) = dyadic_graph(seed), dyadic_belief_and_targets(seed)
    action_mask = np.array([True, True, False]) if seed % 2 else np.array([True, False, True])
    first = rng.random(3) < 0.6
    first[rng.integers(3)] = True
    expected = brute_force_paths(graph, belief, targets, MAX_STEPS, first_allowed=first, action_mask=action_mask)
    path = ViterbiPlanner(targets, max_steps=MAX_STEPS, action_mask=action_mask).path(
        GraphModel(graph), belief, allowed=first)
    if expected is None:
        assert path is None
        return
    actions, states = expected[2][0]
    assert path.actions.tolist() == list(actions) and path.states.tolist() == list(states)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_tie_breaking_gives_one_of_the_optimal_paths(seed):
    graph, (belief, targets) = dyadic_graph(seed), dyadic_belief_and_targets(seed, num_targets=2)
    expected = brute_force_paths(graph, belief, targets, MAX_STEPS)
    path = ViterbiPlanner(targets, max_steps=MAX_STEPS, ties="random").path(
        GraphModel(graph), belief, rng=np.random.default_rng(seed))
    if expected is None:
        assert path is None
        return
    assert (tuple(path.actions.tolist()), tuple(path.states.tolist())) in expected[2]


@pytest.mark.parametrize("seed", range(20))
def test_on_continuous_probabilities_the_path_has_the_brute_force_length_and_score(seed):
    rng = np.random.default_rng(seed)
    graph = rng.dirichlet(np.ones(4) * 0.5, size=(3, 4)) * (rng.random((3, 4, 1)) < 0.8)
    graph[graph < 0.1] = 0.0  # sparse enough that the shortest paths differ in length
    belief = rng.dirichlet(np.ones(4))
    expected = brute_force_paths(graph, belief, [3], MAX_STEPS)
    path = ViterbiPlanner([3], max_steps=MAX_STEPS).path(GraphModel(graph), belief)
    if expected is None:
        assert path is None
        return
    length, best, _ = expected
    assert path.actions.size == length
    # the planner's messages are rescaled at every step, so its product is equal up to rounding only
    np.testing.assert_allclose(path_score(graph, belief, path.actions, path.states), best, rtol=1e-12)
