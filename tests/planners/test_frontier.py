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


def all_pairs(table):
    """Brute force: shortest distances ``(n, n)`` between all states of a successor table (scipy, unweighted)."""
    n = table.shape[0]
    prev, move = np.nonzero(table >= 0)
    graph = coo_matrix((np.ones(prev.size), (prev, table[prev, move])), shape=(n, n)).tocsr()
    return shortest_path(graph, unweighted=True, directed=True)


def distances(table, first_allowed, start):
    """Brute force: shortest distances from ``start`` whose first move is allowed."""
    from_all = all_pairs(table)
    best = np.full(table.shape[0], np.inf)
    for m in np.flatnonzero(first_allowed):
        if table[start, m] >= 0:
            best = np.minimum(best, 1 + from_all[table[start, m]])
    return best


def nearest_preferred(graph, allowed, start):
    """Brute force: ``(distance, targets)`` of the nearest targets of highest preference reached with an
    allowed first move, or None when the plan must be None (``start`` a target, or none reachable)."""
    d = distances(graph.table, allowed[:NUM_MOVES], start)
    reachable = graph.targets & np.isfinite(d)
    if graph.targets[start] or not reachable.any():
        return None
    nearest = d[reachable].min()
    candidates = np.flatnonzero(reachable & (d == nearest))
    return nearest, candidates[graph.pref[candidates] == graph.pref[candidates].max()]


@pytest.mark.parametrize("seed", SEEDS)
def test_the_plan_is_a_shortest_path_to_a_nearest_target_of_highest_preference(seed):
    graph, rng = random_graph(seed)
    start = int(rng.integers(graph.num_states))
    allowed = np.append(rng.random(NUM_MOVES) < 0.8, True)
    plan = FrontierPlanner().plan(graph, start, allowed, np.random.default_rng(seed))
    expected = nearest_preferred(graph, allowed, start)
    if expected is None:
        assert plan is None
        return
    nearest, best = expected
    path = plan.path
    assert path.states[0] == start and path.states[-1] in best
    assert path.actions.size == nearest
    for k, action in enumerate(path.actions):
        assert graph.table[path.states[k], action] == path.states[k + 1]
    assert allowed[plan.action] and plan.action == path.actions[0]
    assert plan.action_probabilities[plan.action] == 1.0


@pytest.mark.parametrize("seed", range(60))
def test_with_first_move_costs_the_plan_begins_with_the_cheapest_first_move_to_a_nearest_preferred_target(seed):
    """Brute force: of every shortest path (first move allowed) to a nearest target of highest preference,
    the least cost of its first move; the plan is a shortest path to such a target that begins so (one
    preference in two graphs, for many ties)."""
    graph, rng = random_graph(seed)
    if seed % 2:
        graph.pref = np.zeros(graph.num_states)
    start = int(rng.integers(graph.num_states))
    allowed = np.append(rng.random(NUM_MOVES) < 0.8, True)
    cost = np.append(rng.integers(0, 4, NUM_MOVES).astype(float), 0.0)
    cost[rng.integers(NUM_MOVES)] = np.inf
    plan = FrontierPlanner().plan(graph, start, allowed, np.random.default_rng(seed), first_move_cost=cost)
    expected = nearest_preferred(graph, allowed, start)
    if expected is None:
        assert plan is None
        return
    nearest, best = expected
    from_all = all_pairs(graph.table)
    cheapest = {int(t): min(cost[m] for m in range(NUM_MOVES) if allowed[m] and graph.table[start, m] >= 0
                            and 1 + from_all[graph.table[start, m], t] == nearest) for t in best}
    least = min(cheapest.values())
    path = plan.path
    assert path.actions.size == nearest and cheapest[int(path.states[-1])] == least
    assert cost[plan.action] == least and allowed[plan.action]
    for k, action in enumerate(path.actions):
        assert graph.table[path.states[k], action] == path.states[k + 1]


def test_first_move_costs_break_ties_between_targets_and_between_parents():
    star = np.full((5, NUM_MOVES), -1)
    star[0] = [1, 2, 3, 4]  # four targets at distance 1
    graph = TableGraph(star, np.array([False, True, True, True, True]), np.zeros(5))
    plans = [FrontierPlanner().plan(graph, 0, np.ones(5, bool), np.random.default_rng(s),
                                    first_move_cost=np.array([3.0, 1, 2, 5, 0])).action for s in range(20)]
    assert set(plans) == {1}
    plans = {FrontierPlanner().plan(graph, 0, np.ones(5, bool), np.random.default_rng(s),
                                    first_move_cost=np.array([1.0, 1, 5, np.inf, 0])).action for s in range(40)}
    assert plans == {0, 1}
    diamond = np.full((4, NUM_MOVES), -1)
    diamond[0, :2] = [1, 2]
    diamond[1, 0] = diamond[2, 0] = 3  # the one target, reached through 1 (found first) or 2
    graph = TableGraph(diamond, np.array([False, False, False, True]), np.zeros(4))
    assert FrontierPlanner().plan(graph, 0, np.ones(5, bool), np.random.default_rng(0)).path.states.tolist() == [
        0, 1, 3]
    plan = FrontierPlanner().plan(graph, 0, np.ones(5, bool), np.random.default_rng(0),
                                  first_move_cost=np.array([4.0, 2, 0, 0, 0]))
    assert plan.path.states.tolist() == [0, 2, 3] and plan.action == 1


def test_first_move_costs_must_be_non_negative_numbers_one_per_action():
    graph, _ = random_graph(0)
    for bad in (np.ones(4), np.array([1.0, np.nan, 0, 0, 0]), np.array([1.0, -1, 0, 0, 0])):
        with pytest.raises(ValueError, match="first_move_cost"):
            FrontierPlanner().plan(graph, 0, np.ones(5, bool), np.random.default_rng(0), first_move_cost=bad)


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
