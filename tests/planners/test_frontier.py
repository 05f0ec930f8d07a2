"""The breadth-first frontier planner against brute force: shortest distances by scipy over random graphs."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from aifgraph.planners.frontier import FrontierPlanner

NUM_MOVES = 4
SEEDS = range(30)


class TableGraph:
    """A graph given by a successor table ``(n, 4)`` (-1: none), a target mask and preferences; the
    actions are 0..3 with a fifth (STAY, never a move)."""

    moves = (0, 1, 2, 3)
    num_actions = 5

    def __init__(self, table, targets, preference):
        self.table, self.targets, self.pref = table, targets, preference
        self.num_states = table.shape[0]

    def successors(self, states):
        return self.table[states]

    def is_target(self, states):
        return self.targets[states]

    def preference(self, states):
        return self.pref[states]


def random_graph(seed, n=25):
    rng = np.random.default_rng(seed)
    table = np.where(rng.random((n, NUM_MOVES)) < 0.45, rng.integers(0, n, (n, NUM_MOVES)), -1)
    targets = rng.random(n) < 0.2
    preference = rng.integers(0, 3, n).astype(float)
    return TableGraph(table, targets, preference), rng


def distances(table, first_allowed, start):
    """Brute force: shortest distances from ``start`` whose first move is allowed (scipy, unweighted)."""
    n = table.shape[0]
    prev, move = np.nonzero(table >= 0)
    graph = coo_matrix((np.ones(prev.size), (prev, table[prev, move])), shape=(n, n)).tocsr()
    from_all = shortest_path(graph, unweighted=True, directed=True)
    best = np.full(n, np.inf)
    for m in np.flatnonzero(first_allowed):
        if table[start, m] >= 0:
            best = np.minimum(best, 1 + from_all[table[start, m]])
    return best


@pytest.mark.parametrize("seed", SEEDS)
def test_the_plan_is_a_shortest_path_to_a_nearest_target_of_highest_preference(seed):
    graph, rng = random_graph(seed)
    start = int(rng.integers(graph.num_states))
    allowed = np.append(rng.random(NUM_MOVES) < 0.8, True)
    plan = FrontierPlanner().plan(graph, start, allowed, np.random.default_rng(seed))
    d = distances(graph.table, allowed[:NUM_MOVES], start)
    reachable = graph.targets & np.isfinite(d)
    if graph.targets[start] or not reachable.any():
        assert plan is None
        return
    nearest = d[reachable].min()
    candidates = np.flatnonzero(reachable & (d == nearest))
    best = candidates[graph.pref[candidates] == graph.pref[candidates].max()]
    path = plan.path
    assert path.states[0] == start and path.states[-1] in best
    assert path.actions.size == nearest
    for k, action in enumerate(path.actions):
        assert graph.table[path.states[k], action] == path.states[k + 1]
    assert allowed[plan.action] and plan.action == path.actions[0]
    assert plan.action_probabilities[plan.action] == 1.0


def test_ties_are_drawn_with_the_callers_generator_and_only_then():
    # a star: four targets at distance 1, equal preference
    table = np.full((5, NUM_MOVES), -1)
    table[0] = [1, 2, 3, 4]
    graph = TableGraph(table, np.array([False, True, True, True, True]), np.zeros(5))
    chosen = {FrontierPlanner().plan(graph, 0, np.ones(5, bool), np.random.default_rng(s)).action for s in range(40)}
    assert chosen == {0, 1, 2, 3}
    graph.pref = np.array([0.0, 0.0, 1.0, 0.0, 0.0])  # one target preferred: no draw
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert FrontierPlanner().plan(graph, 0, np.ones(5, bool), rng).action == 1
    assert rng.bit_generator.state == state


def test_min_and_max_steps_bound_the_plan():
    table = np.full((6, NUM_MOVES), -1)
    table[np.arange(5), 1] = np.arange(1, 6)  # a chain 0 -> 1 -> ... -> 5
    targets = np.zeros(6, bool)
    targets[3] = True
    graph = TableGraph(table, targets, np.zeros(6))
    allowed = np.ones(5, bool)
    rng = np.random.default_rng(0)
    assert FrontierPlanner().plan(graph, 0, allowed, rng).path.states.tolist() == [0, 1, 2, 3]
    assert FrontierPlanner(max_steps=2).plan(graph, 0, allowed, rng) is None
    assert FrontierPlanner(min_steps=4).plan(graph, 0, allowed, rng) is None
    assert FrontierPlanner(min_steps=3).plan(graph, 0, allowed, rng) is not None
    allowed[1] = False
    assert FrontierPlanner().plan(graph, 0, allowed, rng) is None


@pytest.mark.parametrize("kwargs", [{"max_steps": 0}, {"min_steps": 0}, {"max_steps": True}, {"min_steps": 1.5}])
def test_bad_limits_are_refused(kwargs):
    with pytest.raises(ValueError, match="steps"):
        FrontierPlanner(**kwargs)


def test_bad_inputs_are_refused():
    graph, _ = random_graph(0)
    with pytest.raises(ValueError, match="allowed"):
        FrontierPlanner().plan(graph, 0, np.ones(3, bool), np.random.default_rng(0))
    with pytest.raises(ValueError, match="start"):
        FrontierPlanner().plan(graph, graph.num_states, np.ones(5, bool), np.random.default_rng(0))
