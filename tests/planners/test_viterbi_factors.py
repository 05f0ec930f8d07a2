"""The max-product planner on POMDPs of several factors: the graph over joint states against a loop over
every joint state, and the planned path against brute-force enumeration of every path."""

import itertools

import numpy as np
import pytest

from aifgraph.models.pomdp import POMDP, Agent
from aifgraph.models.pomdp.planning_model import MAX_GRAPH_ENTRIES, POMDPPlanningModel
from aifgraph.planners import ViterbiPlanner


def sparse_conditional(rng, shape, keep=0.3):
    """A conditional over axis 0 with many zeros (each column keeps at least one entry)."""
    x = rng.uniform(0.1, 1.0, size=shape) * (rng.uniform(size=shape) < keep)
    first = np.zeros(shape, dtype=bool)
    first[(rng.integers(shape[0], size=shape[1:]),) + tuple(np.indices(shape[1:]))] = True
    x = np.where(first & (x.sum(axis=0, keepdims=True) == 0), 1.0, x)
    return x / x.sum(axis=0)


def coupled_model(seed):
    """Factor 0: 3 states, 2 actions; factor 1: 2 states, 3 actions, its transition reading factor 0."""
    rng = np.random.default_rng(seed)
    B = [sparse_conditional(rng, (3, 3, 2)), sparse_conditional(rng, (2, 2, 3, 3))]
    A = [np.full((2, 3), 0.5)]
    return POMDP(A, B, A_dependencies=[[0]], B_dependencies=[[0], [1, 0]])


def joint_graph_by_loops(pomdp) -> np.ndarray:
    """``T[a, s, s']`` by a loop over every joint action and pair of joint states."""
    sizes, controls = pomdp.num_states, pomdp.num_controls
    states = list(itertools.product(*[range(n) for n in sizes]))
    actions = list(itertools.product(*[range(u) for u in controls]))
    T = np.zeros((len(actions), len(states), len(states)))
    for (i, a), (j, s), (k, t) in itertools.product(enumerate(actions), enumerate(states), enumerate(states)):
        p = 1.0
        for f, (b, deps) in enumerate(zip(pomdp.B, pomdp.B_dependencies)):
            p *= b[(t[f],) + tuple(s[d] for d in deps) + (a[f],)]
        T[i, j, k] = p
    return T


def brute_force(T, belief, targets, max_steps):
    """``(K, best score)``: the fewest steps at which some path reaches a target with a positive score
    ``b(s_0) prod T[a_k, s_k, s_k+1]``, and the best score among the paths of that length (every state
    sequence; given the states, the steps' actions are independent, so each step takes its best)."""
    n = T.shape[1]
    best_step = T.max(axis=0)
    for K in range(max_steps + 1):
        best = 0.0
        for states in itertools.product(range(n), repeat=K + 1):
            if states[-1] in targets and belief[states[0]] > 0:
                score = belief[states[0]] * np.prod([best_step[states[k], states[k + 1]] for k in range(K)])
                best = max(best, score)
        if best > 0:
            return K, best
    return None, 0.0


def case(seed):
    """A coupled model, a belief (two possible states of factor 0, a known state of factor 1) as blocks and
    as the joint, and a target that carries no belief (one not reachable in one step when there is one)."""
    pomdp = coupled_model(seed)
    rng = np.random.default_rng(100 + seed)
    blocks = [rng.dirichlet(np.ones(3)) * (np.arange(3) != rng.integers(3)), np.eye(2)[rng.integers(2)]]
    blocks[0] /= blocks[0].sum()
    joint = np.multiply.outer(*blocks).ravel()
    one_step = (joint[:, None] * joint_graph_by_loops(pomdp).max(axis=0)).max(axis=0) > 0
    far = np.flatnonzero((joint == 0) & ~one_step)
    targets = [int(rng.choice(far if far.size else np.flatnonzero(joint == 0)))]
    return pomdp, blocks, joint, targets


@pytest.mark.parametrize("seed", range(4))
def test_the_joint_graph_equals_a_loop_over_joint_states(seed):
    pomdp = coupled_model(seed)
    graph = POMDPPlanningModel(pomdp).transition_graph()
    np.testing.assert_allclose(graph, joint_graph_by_loops(pomdp), rtol=0, atol=1e-15)
    np.testing.assert_allclose(graph.sum(axis=2), 1.0, atol=1e-12)


@pytest.mark.parametrize("seed", range(8))
def test_the_path_on_two_factors_is_the_brute_force_optimum(seed):
    pomdp, blocks, joint, targets = case(seed)
    view = POMDPPlanningModel(pomdp)
    T = joint_graph_by_loops(pomdp)
    steps, best = brute_force(T, joint, set(targets), 3)
    path = ViterbiPlanner(targets=targets, max_steps=3).path(view, np.concatenate(blocks))
    if steps is None:
        assert path is None
        return
    assert path.actions.size == steps and int(path.states[-1]) in targets
    score = joint[path.states[0]] * np.prod([T[a, s, t] for a, s, t in zip(path.actions, path.states[:-1], path.states[1:])])
    assert abs(score - best) < 1e-12 * max(best, 1.0)


def test_some_case_needs_more_than_one_step():
    """The brute-force test above is not trivial: some of its cases need two steps or more."""
    lengths = []
    for seed in range(8):
        pomdp, blocks, _, targets = case(seed)
        path = ViterbiPlanner(targets=targets, max_steps=3).path(POMDPPlanningModel(pomdp), np.concatenate(blocks))
        lengths.append(None if path is None else path.actions.size)
    assert any(k is not None and k >= 2 for k in lengths), lengths


def test_the_agent_plans_a_path_on_two_factors():
    pomdp, blocks, _, targets = case(3)
    view = POMDPPlanningModel(pomdp)
    agent = Agent(pomdp, planner=ViterbiPlanner(targets=targets, max_steps=6), rng=0)
    agent.qs = blocks  # exact zeros (a posterior by inference is floored above 0 everywhere)
    plan = agent.infer_policies()
    action = agent.sample_action()
    assert plan.path is not None and plan.path.actions.size >= 1 and plan.path.states[-1] == targets[0]
    assert action.tolist() == view.factor_actions(plan.path.actions[0]).tolist()


def test_a_joint_graph_too_large_is_refused_by_name():
    n = 70  # 2 x 70 x 70 joint states... with 4 joint actions
    B = [np.full((n, n, 2), 1.0 / n), np.full((n, n, 2), 1.0 / n)]
    pomdp = POMDP([np.full((2, n), 0.5)], B, A_dependencies=[[0]])
    assert 4 * (n * n) ** 2 > MAX_GRAPH_ENTRIES
    with pytest.raises(ValueError, match="MAX_GRAPH_ENTRIES"):
        POMDPPlanningModel(pomdp).transition_graph()
