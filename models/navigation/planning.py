"""The navigation model as a planner sees it: dense, restricted to the states a plan can reach.

A plan of ``depth`` steps from a belief can only put mass on states within ``depth`` transitions of the
belief's support, so the planner is given the model restricted to those states (:func:`local_view`), a
few dozen whatever the size of the map. The restriction is exact for plans of at most ``depth`` steps.

:class:`DensePlanningModel` implements :class:`~planners.protocol.PlanningModel` on dense tables:

- ``predict_states``: ``q' = B[:, :, a] q`` per row.
- ``score``: per step ``neg_efe = I(o, p; s) + utility + novelty``:

  * ``I(o, p; s) = H[q(o, p)] - E_q(s) H[P(o, p | s)]`` with ``P(o, p | s) = A_o[o, s] A_p[p, s]``, the joint
    colour-and-pose mutual information. When every ``A_p`` column is one-hot and no two states share a pose,
    ``p`` identifies ``s`` and the mutual information is exactly ``H[q(s)]`` (used then; the general
    formula otherwise).
  * utility ``q(o) . ln softmax(C)`` (pymdp legacy's form).
  * novelty of ``pA_o``: ``q(o) . (W q(s))`` with ``W = 1/a - 1/a0`` where ``a > 0`` (pymdp legacy).

Entropies use ``0 ln 0 = 0`` (no floor).

:class:`GraphView` (from :func:`graph_view`) is the model as the max-product planner sees it
(:class:`~planners.protocol.TransitionGraph`), on the states a path of ``max_steps`` can reach:
``transition_graph(pseudocount_free=True)`` is ``B_s`` of the counts actually learnt or imagined (no prior:
with ``sparse_transitions`` the Dirichlet counts less the ``transition_prior`` on each new state's
self-loops), renormalised (a move with nothing learnt has no successor); STAY stays the identity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import entr

from aifgraph.factorgraph.sparse import EMPTY

from .model import MOVES, NUM_ACTIONS, REVERSE, STAY, PoseStateModel, moved


def _log_softmax(c: np.ndarray) -> np.ndarray:
    z = c - c.max()
    return z - np.log(np.exp(z).sum())


@dataclass(frozen=True)
class ScoreTerms:
    """Which terms a step's ``neg_efe`` has.

    Attributes:
        info_gain: the joint colour-and-pose mutual information.
        preferences: ``C`` over colour outcomes (log-preferences, softmaxed), or None for no utility.
        novelty: the ``pA_o`` novelty.
    """

    info_gain: bool = True
    preferences: np.ndarray | None = None
    novelty: bool = False


class DensePlanningModel:
    """A pose-state-observation model on dense tables, for planners.

    Args:
        B: ``(m, m, 5)`` transitions ``[next, prev, action]``, STAY the identity.
        A_o: ``(num_colours, m)`` colour likelihood.
        A_p: ``(num_poses, m)`` pose likelihood.
        terms: the score's terms.
        colour_counts: ``(num_colours, m)`` Dirichlet counts of ``A_o`` (needed for novelty).
    """

    stay_action = STAY
    reverse_actions = REVERSE

    def __init__(self, B: np.ndarray, A_o: np.ndarray, A_p: np.ndarray, terms: ScoreTerms = ScoreTerms(),
                 colour_counts: np.ndarray | None = None):
        m = B.shape[1]
        if B.shape != (m, m, NUM_ACTIONS) or A_o.shape[1] != m or A_p.shape[1] != m:
            raise ValueError(f"B must be (m, m, {NUM_ACTIONS}) and A_o, A_p (., m); got {B.shape}, {A_o.shape}, {A_p.shape}")
        if terms.novelty and colour_counts is None:
            raise ValueError("colour_counts are needed to score novelty")
        self.num_states = m
        self.num_actions = NUM_ACTIONS
        self.terms = terms
        self.B = B
        self.A_o = A_o
        self.A_p = A_p
        self._transposed = [np.ascontiguousarray(B[:, :, a].T) for a in range(NUM_ACTIONS)]
        one_hot = np.all((A_p == 0) | (A_p == 1), axis=0) & (A_p.sum(axis=0) == 1)
        self.poses_identify_states = bool(one_hot.all() and np.all(A_p.sum(axis=1) <= 1))
        if terms.info_gain and not self.poses_identify_states:
            joint = (A_o[:, None, :] * A_p[None, :, :]).reshape(-1, m)
            keep = joint.any(axis=1)
            self._joint = joint[keep]
            self._ambiguity = entr(self._joint).sum(axis=0)
        if terms.preferences is not None:
            self._log_preferences = _log_softmax(np.asarray(terms.preferences, dtype=np.float64))
        if terms.novelty:
            a = np.asarray(colour_counts, dtype=np.float64)
            a0 = a.sum(axis=0, keepdims=True)
            self._novelty = np.where(a > 0, 1.0 / np.where(a > 0, a, 1.0) - 1.0 / np.where(a0 > 0, a0, 1.0), 0.0)

    def predict_states(self, beliefs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        out = np.empty_like(beliefs)
        for a in np.unique(actions):
            rows = actions == a
            out[rows] = beliefs[rows] @ self._transposed[a]
        return out

    def predict_outcomes(self, beliefs: np.ndarray):
        """``q(o)`` ``(N, num_colours)`` when utility or novelty is scored, else None."""
        if self.terms.preferences is None and not self.terms.novelty:
            return None
        return beliefs @ self.A_o.T

    def score(self, beliefs: np.ndarray, outcomes) -> np.ndarray:
        total = np.zeros(beliefs.shape[0])
        if self.terms.info_gain:
            total += self.info_gain(beliefs)
        if self.terms.preferences is not None:
            total += outcomes @ self._log_preferences
        if self.terms.novelty:
            total += (outcomes * (beliefs @ self._novelty.T)).sum(axis=1)
        return total

    def info_gain(self, beliefs: np.ndarray) -> np.ndarray:
        """``I(o, p; s)`` per row of ``beliefs`` ``(N, m)``."""
        if self.poses_identify_states:
            return entr(beliefs).sum(axis=1)
        joint = beliefs @ self._joint.T
        return entr(joint).sum(axis=1) - beliefs @ self._ambiguity


def reachable_states(model: PoseStateModel, support: np.ndarray, depth: int) -> np.ndarray:
    """The states within ``depth`` transitions (non-zero ``B`` entries) of ``support``, sorted (every state
    when ``B`` has the authors' uniform prior, under which every entry is non-zero)."""
    if not model.config.sparse_transitions:
        return np.arange(model.num_states)
    reached = np.zeros(model.num_states, dtype=bool)
    reached[support] = True
    frontier = np.asarray(support, dtype=np.int64)
    rows, probs = model.B.rows, model.B.probs
    for _ in range(depth):
        successors = rows[frontier]
        successors = successors[probs[frontier] > 0]
        fresh = np.unique(successors[~reached[successors]])
        if not fresh.size:
            break
        reached[fresh] = True
        frontier = fresh
    return np.flatnonzero(reached)


def capped_belief(model: PoseStateModel, belief: np.ndarray, depth: int, limit: int) -> np.ndarray:
    """``belief`` kept on its most probable states, in decreasing order, as long as the states within ``depth``
    transitions of those kept number at most ``limit`` (the most probable state is always kept), renormalised.

    So that a plan from a belief spread over much of the map (while lost) is made on a view of at most about
    ``limit`` states: the cost is that of the states looked at, not of the map.
    """
    support = np.flatnonzero(belief)
    order = support[np.argsort(-belief[support], kind="stable")]
    reached = np.zeros(model.num_states, dtype=bool)
    kept = []
    for state in order[:limit]:
        around = reachable_states(model, np.array([state]), depth)
        fresh = around[~reached[around]]
        if kept and reached.sum() + fresh.size > limit:
            break
        reached[fresh] = True
        kept.append(state)
    capped = np.zeros_like(belief)
    capped[kept] = belief[kept]
    return capped / capped.sum()


def local_view(model: PoseStateModel, belief: np.ndarray, depth: int, terms: ScoreTerms,
               observe_pose: bool = True) -> tuple[DensePlanningModel, np.ndarray]:
    """``model`` restricted to the states a ``depth``-step plan from ``belief`` can reach.

    Args:
        observe_pose: whether the agent will observe its pose (False while it is lost: ``A_p`` is then one
            outcome certain at every state, and the information gain is the colour's alone).

    ``B`` is the model's (prior included). With ``sparse_transitions`` and ``unlearnt_moves == "uniform"``, a
    move with nothing learnt or imagined leads to every state of the view alike (see
    :class:`~models.navigation.config.NavigationConfig`).

    Returns:
        The dense planning model and ``states`` ``(m,)``: local state ``i`` is model state ``states[i]``.
    """
    states = reachable_states(model, np.flatnonzero(belief), depth)
    B = model.transition_block(states, states, np.arange(NUM_ACTIONS))
    if model.config.sparse_transitions and model.config.unlearnt_moves == "uniform":
        _, counts = learnt_counts(model, states)
        prev, move = np.nonzero(counts[:, list(MOVES)].sum(axis=2) <= 0)
        B[:, prev, np.asarray(MOVES)[move]] = 1.0 / states.size
    if not observe_pose:
        A_p = np.ones((1, states.size))
    elif model.config.certain_pose:
        A_p = model.pose_block(np.unique(model.state_pose[states]), states)
    else:
        A_p = model.pose_block(np.arange(model.pose.num_states), states)
    A_o = model.colour_table()[:, states]
    counts = model.A_o.counts[:, states] if terms.novelty else None
    return DensePlanningModel(B, A_o, A_p, terms, counts), states


class GraphView:
    """A pose-state-observation model's transitions on a set of states, with the targets to plan to.

    Args:
        learnt: ``(5, m, m)`` ``T[a, prev, next]`` of the learnt and imagined counts (no prior), keeping only
            each move's most probable successors (rows hold those probabilities, or are zero).
        full: ``(5, m, m)`` ``T[a, prev, next]`` of ``B_s`` as it is (with the prior).
        goals: local indices of the target states.
    """

    stay_action = STAY

    def __init__(self, learnt: np.ndarray, full: np.ndarray, goals: np.ndarray):
        self.num_actions, self.num_states = full.shape[0], full.shape[1]
        self._learnt = learnt
        self._full = full
        self._goals = np.asarray(goals, dtype=np.int64)

    def transition_graph(self, pseudocount_free: bool = True) -> np.ndarray:
        return self._learnt if pseudocount_free else self._full

    def goal_states(self) -> np.ndarray:
        return self._goals


def learnt_counts(model: PoseStateModel, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The slots of ``B_s`` at ``states``: ``rows`` and the counts learnt or imagined, both ``(m, 5, K)``.

    The counts are ``B_s``'s learnt counts: with ``sparse_transitions``, less the ``transition_prior`` every new
    state's moves get on their self-loop (the authors' uniform prior is not in the slots).
    """
    rows = model.B.rows[states]
    counts = model.B.counts[states].copy()
    if model.config.sparse_transitions:
        self_loop = rows == states[:, None, None]
        counts[:, list(MOVES), :] -= np.where(self_loop[:, list(MOVES), :], model.config.transition_prior, 0.0)
    return rows, np.maximum(counts, 0.0)


def graph_view(model: PoseStateModel, belief: np.ndarray, max_steps: int,
               goals: np.ndarray) -> tuple[GraphView, np.ndarray]:
    """``model`` on the states within ``max_steps`` transitions of ``belief``'s support, as a :class:`GraphView`.

    Args:
        goals: model state indices to plan to (those outside the view are dropped).

    Returns:
        The view and ``states`` ``(m,)``: local state ``i`` is model state ``states[i]``.
    """
    states = reachable_states(model, np.flatnonzero(belief), max_steps)
    local = np.full(model.num_states, EMPTY, dtype=np.int64)
    local[states] = np.arange(states.size)
    rows, counts = learnt_counts(model, states)
    total = counts.sum(axis=2, keepdims=True)
    learnt_probs = counts / np.where(total > 0, total, 1.0)
    # a move leads only to its most probable successors: a wall learnt by bumping (its self-loop) outweighs
    # the imagined room behind it, which then stops being reachable that way
    learnt_probs = np.where(learnt_probs >= learnt_probs.max(axis=2, keepdims=True), learnt_probs, 0.0)
    learnt = np.zeros((NUM_ACTIONS, states.size, states.size))
    inside = (rows != EMPTY) & (local[np.where(rows == EMPTY, 0, rows)] != EMPTY)
    prev, action, slot = np.nonzero(inside)
    np.add.at(learnt, (action, prev, local[rows[prev, action, slot]]), learnt_probs[prev, action, slot])
    full = np.moveaxis(model.transition_block(states, states, np.arange(NUM_ACTIONS)), (2, 1, 0), (0, 1, 2))
    goals = np.asarray(goals, dtype=np.int64)
    goals = local[goals[local[goals] != EMPTY]] if goals.size else goals
    return GraphView(learnt, np.ascontiguousarray(full), goals), states


class FrontierView:
    """The model as the breadth-first planner sees it (:class:`~planners.frontier.SparseGraph`): each move of
    a state leads to its most probable successor under the counts learnt or imagined (no prior), or nowhere
    (-1) when that successor is the state itself (a wall) or nothing is learnt of the move. The targets are
    the unvisited states; the preference of a target is minus the number of its four neighbouring poses that
    hold no visited state (the rooms that may still be unknown around it), so that among the nearest
    unvisited rooms the one most closed in by visited rooms is entered first (Warnsdorff's rule for paths
    that visit every cell once: a room left behind with no unvisited neighbour costs a trip back later).
    """

    moves = tuple(MOVES)

    def __init__(self, model: PoseStateModel):
        self.model = model
        self.num_states = model.num_states
        self.num_actions = NUM_ACTIONS

    def successors(self, states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=np.int64)
        rows, counts = learnt_counts(self.model, states)
        rows, counts = rows[:, list(MOVES), :], counts[:, list(MOVES), :]
        best = counts.argmax(axis=2)
        target = np.take_along_axis(rows, best[:, :, None], axis=2)[:, :, 0]
        known = np.take_along_axis(counts, best[:, :, None], axis=2)[:, :, 0] > 0
        return np.where(known & (target != states[:, None]), target, EMPTY)

    def is_target(self, states: np.ndarray) -> np.ndarray:
        return ~self.model.visited[np.asarray(states, dtype=np.int64)]

    def preference(self, states: np.ndarray) -> np.ndarray:
        model = self.model
        visited = model.visited
        result = np.empty(len(states))
        for k, state in enumerate(np.asarray(states, dtype=np.int64)):
            pose = model.poses[int(model.state_pose[state])]
            open_around = 0
            for move in MOVES:
                neighbour = model.state_at(moved(pose, move))
                open_around += neighbour is None or not visited[neighbour]
            result[k] = -open_around
        return result
