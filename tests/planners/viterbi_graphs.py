"""Small transition graphs for the Viterbi planner tests, and the brute-force reference."""

import itertools

import numpy as np

DYADIC_ROWS = ([1.0], [0.5, 0.5], [0.5, 0.25, 0.25], [0.25, 0.25, 0.25, 0.25])
"""Row patterns whose products and ratios are exact in floating point, so that ties are exact ties."""


class GraphModel:
    """A :class:`~planners.protocol.TransitionGraph` from dense ``T[a, prev, next]``, with an optional prior."""

    def __init__(self, learnt, full=None, stay_action=None, goals=None):
        self.learnt = np.asarray(learnt, dtype=np.float64)
        self.full = self.learnt if full is None else np.asarray(full, dtype=np.float64)
        self.num_actions, self.num_states = self.learnt.shape[:2]
        self.stay_action = stay_action
        self.goals = goals

    def transition_graph(self, pseudocount_free=True):
        return self.learnt if pseudocount_free else self.full

    def goal_states(self):
        return np.asarray(self.goals)


def dyadic_graph(seed, num_states=6, num_actions=3, empty=0.3):
    """``(A, N, N)`` on a ring: each row one or two entries of :data:`DYADIC_ROWS` among the state and its two
    neighbours (so that shortest paths have several lengths); a fraction ``empty`` of the rows all zero."""
    rng = np.random.default_rng(seed)
    graph = np.zeros((num_actions, num_states, num_states))
    for a, i in itertools.product(range(num_actions), range(num_states)):
        if rng.random() < empty:
            continue
        row = DYADIC_ROWS[rng.integers(2)]
        near = (i + np.array([-1, 0, 1])) % num_states
        graph[a, i, rng.choice(near, size=len(row), replace=False)] = row
    return graph


def dyadic_belief_and_targets(seed, num_states=6, num_targets=1):
    """A belief (0.75, 0.25) on two neighbouring states of the ring and ``num_targets`` targets from the
    opposite side (two or more steps away)."""
    r = int(np.random.default_rng(seed).integers(num_states))
    belief = np.zeros(num_states)
    belief[[r, (r + 1) % num_states]] = (0.75, 0.25)
    return belief, sorted((r + 3 + np.arange(num_targets)) % num_states)


def brute_force_paths(graph, belief, targets, max_steps, first_allowed=None, action_mask=None):
    """Every optimal path by enumerating all action and state sequences (those of score 0 skipped as they go),
    shortest length first.

    Returns ``(K, best score, [(actions, states), ...])`` with the optimal paths sorted by the planner's
    documented tie key ``(s_K, a_{K-1}, s_{K-1}, ..., a_0, s_0)``, or None when no target is reachable.
    """
    num_actions, n, _ = graph.shape
    usable = np.ones(num_actions, bool) if action_mask is None else np.asarray(action_mask)
    first = usable if first_allowed is None else usable & np.asarray(first_allowed)
    level = [(belief[s], (), (s,)) for s in range(n) if belief[s] > 0]
    for k in range(max_steps + 1):
        found = [(score, a, s) for score, a, s in level if s[-1] in targets]
        if found:
            best = max(score for score, _, _ in found)
            optimal = [(a, s) for score, a, s in found if score == best]

            def key(path):
                actions, states = path
                return tuple(v for pair in zip(states[::-1], (*actions[::-1], -1)) for v in pair)

            return k, best, sorted(optimal, key=key)
        actions = np.flatnonzero(first if k == 0 else usable)
        level = [(score * graph[a, s[-1], j], (*acts, int(a)), (*s, j))
                 for score, acts, s in level for a in actions for j in range(n) if graph[a, s[-1], j] > 0]
    return None


def path_score(graph, belief, actions, states):
    score = belief[states[0]]
    for step, action in enumerate(actions):
        score *= graph[action, states[step], states[step + 1]]
    return score
