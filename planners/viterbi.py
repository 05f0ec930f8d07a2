"""Max-product (Viterbi) planning: the shortest, then most probable, path from a belief to a set of target states.

The model is seen through :class:`~planners.protocol.TransitionGraph`: its transitions as a graph
``T[a, prev, next]`` (linear space, rows normalised over ``next`` or zero; dense, or one sparse matrix per
action, which the search keeps sparse: memory of the stored transitions, never ``N x N``), by default without prior /
pseudocount mass (``transition_graph(pseudocount_free=True)``), so that a transition never learnt is
impossible rather than merely unlikely.

A path of ``K`` steps ``s_0 -a_0-> s_1 ... -a_{K-1}-> s_K`` from the belief ``b`` scores
``b(s_0) prod_k T[a_k, s_k, s_{k+1}]``. The planner finds the smallest ``K`` at which a target has a
positive score, then the highest-scoring path of that length:

- forward, max-product through :func:`factorgraph.kernel.contract` under ``MAX``: ``m_0 = b`` and
  ``m_{k+1}(j) = max_i m_k(i) max_a T[a, i, j]``, each message scaled to a maximum of 1 (the argmax is
  unchanged), until some target has ``m_K > 0``. Step 0 uses the actions both ``allowed`` (the caller's
  first-step mask, e.g. the open moves) and in ``action_mask`` (the planner's mask, every step); later steps
  use ``action_mask``;
- backtrace: the target of highest ``m_K``, then at each step back the (action, state) pair of highest
  ``m_k(i) T[a, i, s_{k+1}]`` among that step's actions.

Ties (exactly equal scores): with ``ties="first"`` (the default) the lowest index wins: the lowest target,
then, from the last step back, the lowest action and, for it, the lowest state; among the optimal paths this
is the first in the order of the key ``(s_K, a_{K-1}, s_{K-1}, ..., a_0, s_0)``. With ``ties="random"`` a
tie is broken uniformly with the caller's generator (which is drawn from only where there is a tie; the CSCG
baselines' rule).

A model of several state factors (one that states ``factor_sizes``, as
:class:`~models.pomdp.planning_model.POMDPPlanningModel` does) gives its graph over the joint states, the
``prod(factor_sizes)`` combinations of the factors' states (the last factor fastest, ``numpy.ravel_multi_index``
order) under its joint actions; the planner takes the belief row (the factors' blocks side by side) as the
product of its blocks, the mean-field joint belief, and targets and the path's states are joint indices.

As a :class:`~planners.protocol.Planner`, the plan's action is the path's first; when there is no move to
make (a target already carries belief, or none is reachable within ``max_steps``) it is the model's STAY if
it has one and it is allowed, else a uniformly random allowed action.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import sparse

from aifgraph.factorgraph.kernel import contract
from aifgraph.factorgraph.semiring import MAX

from .protocol import Path, Plan, TransitionGraph, check_plan_inputs

TIES = ("first", "random")
"""Tie-breaking rules (module docstring)."""
DEFAULT_MAX_STEPS = 100
"""The longest path tried by default (longer than any shortest path in the paper's worlds)."""


class ViterbiPlanner:
    """The shortest most-probable path to a set of target states (module docstring).

    Args:
        targets: state indices to reach; None: the model's own ``goal_states()`` at each plan.
        max_steps: the longest path tried (>= 0).
        action_mask: ``(num_actions,)`` bools, the actions a path may use at every step; None: all.
        ties: ``"first"`` or ``"random"`` (module docstring).
        pseudocount_free: plan on ``transition_graph(pseudocount_free=True)`` (the default: only learnt
            mass), or on the model's full transitions.
    """

    def __init__(self, targets=None, max_steps: int = DEFAULT_MAX_STEPS, action_mask=None, ties: str = "first",
                 pseudocount_free: bool = True):
        if targets is not None:
            targets = np.asarray(targets)
            if targets.ndim != 1 or targets.size == 0 or targets.dtype.kind not in "iu":
                raise ValueError(f"targets must be a non-empty 1-d array of state indices, got {targets!r}")
            targets = np.unique(targets.astype(np.int64))
            if targets[0] < 0:
                raise ValueError(f"targets must be state indices >= 0, got {targets[0]}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 0:
            raise ValueError(f"max_steps must be an int >= 0, got {max_steps!r}")
        if action_mask is not None:
            action_mask = np.asarray(action_mask)
            if action_mask.ndim != 1 or action_mask.dtype != bool or not action_mask.any():
                raise ValueError(f"action_mask must be a 1-d bool array with at least one True, got {action_mask!r}")
        if ties not in TIES:
            raise ValueError(f"ties must be one of {TIES}, got {ties!r}")
        self.targets = targets
        self.max_steps = int(max_steps)
        self.action_mask = action_mask
        self.ties = ties
        self.pseudocount_free = bool(pseudocount_free)

    def path(self, model: TransitionGraph, belief, allowed=None, rng: np.random.Generator | None = None) -> Path | None:
        """The planned path from ``belief``, or None when no target is reachable within ``max_steps``.

        Args:
            model: the graph (:class:`~planners.protocol.TransitionGraph`).
            belief: ``(num_states,)`` non-negative, not all zero (need not be normalised).
            allowed: ``(num_actions,)`` bools, the actions the first step may take; None: all.
            rng: the generator for ``ties="random"``.
        """
        return self._search(model, belief, allowed, rng)[0]

    def plan(self, model: TransitionGraph, belief: np.ndarray, allowed: np.ndarray,
             rng: np.random.Generator) -> Plan:
        """A :class:`~planners.protocol.Plan` whose action is the path's first (module docstring)."""
        belief, allowed = check_plan_inputs(model, belief, allowed)
        path, num_messages = self._search(model, belief, allowed, rng)
        probabilities = np.zeros(model.num_actions)
        if path is not None and path.actions.size:
            action = int(path.actions[0])
        elif model.stay_action is not None and allowed[model.stay_action]:
            action = int(model.stay_action)
        else:
            action = int(rng.choice(np.flatnonzero(allowed)))
            probabilities[allowed] = 1.0 / allowed.sum()
        if not probabilities.any():
            probabilities[action] = 1.0
        nan = np.full(model.num_actions, np.nan)
        num_policies = int(path is not None and path.actions.size > 0)
        return Plan(action, probabilities, probabilities.copy(), nan, num_policies, num_messages, path)

    # --- the search ----------------------------------------------------------------------------------------

    def _search(self, model: TransitionGraph, belief, allowed, rng) -> tuple[Path | None, int]:
        """``(path or None, number of forward messages computed)``."""
        num_actions = model.num_actions
        n = _graph_size(model)
        belief = _checked_belief(_graph_belief(model, belief), n)
        graph = _checked_graph(model.transition_graph(pseudocount_free=self.pseudocount_free), num_actions, n)
        targets = self._targets(model, n)
        usable = np.ones(num_actions, dtype=bool) if self.action_mask is None else self.action_mask
        if usable.shape != (num_actions,):
            raise ValueError(f"action_mask must have shape ({num_actions},) for this model, got {usable.shape}")
        first = usable.copy()
        if allowed is not None:
            allowed = np.asarray(allowed)
            if allowed.shape != (num_actions,) or allowed.dtype != bool:
                raise ValueError(f"allowed must be ({num_actions},) bools, got {allowed.dtype} {allowed.shape}")
            first &= allowed
        if self.ties == "random" and not isinstance(rng, np.random.Generator):
            raise TypeError(f"ties='random' needs rng, a numpy.random.Generator, got {type(rng).__name__}")
        if targets.size == 0:
            return None, 0
        masks = (first, usable)
        best_moves = [_best_moves(graph, first, n)]  # (prev, next)
        best_moves.append(best_moves[0] if (usable == first).all() else _best_moves(graph, usable, n))
        messages = [belief / belief.max()]
        while messages[-1][targets].max() <= 0:
            if len(messages) > self.max_steps:
                return None, len(messages) - 1
            step = _max_step(best_moves[0 if len(messages) == 1 else 1], messages[-1])
            if step.max() <= 0:
                return None, len(messages)
            messages.append(step / step.max())
        last = targets[self._pick(messages[-1][targets], rng)]
        states = [int(last)]
        actions: list[int] = []
        for k in reversed(range(len(messages) - 1)):
            mask = masks[0 if k == 0 else 1]
            scores = np.where(mask[:, None], messages[k][None, :] * _into(graph, states[-1]), 0.0)  # (A, prev)
            action, state = divmod(self._pick(scores.ravel(), rng), n)
            actions.append(action)
            states.append(state)
        path = Path(np.array(actions[::-1], dtype=np.int64), np.array(states[::-1], dtype=np.int64))
        return path, len(messages) - 1

    def _targets(self, model: TransitionGraph, n: int) -> np.ndarray:
        if self.targets is None:
            if not hasattr(model, "goal_states"):
                raise TypeError(f"{type(model).__name__} has no goal_states(): give the planner targets")
            targets = np.unique(np.asarray(model.goal_states(), dtype=np.int64))
        else:
            targets = self.targets
        if targets.size and (targets[0] < 0 or targets[-1] >= n):
            raise ValueError(f"targets must be state indices in [0, {n}), got {targets[0]}..{targets[-1]}")
        return targets

    def _pick(self, scores: np.ndarray, rng) -> int:
        """Index of the maximum of ``scores``; exact ties by ``self.ties``."""
        best = np.flatnonzero(scores == scores.max())
        if best.size == 1 or self.ties == "first":
            return int(best[0])
        return int(rng.choice(best))


def _graph_size(model) -> int:
    """The graph's number of states: ``num_states``, or with several factors ``prod(factor_sizes)``."""
    sizes = tuple(getattr(model, "factor_sizes", ()))
    return int(np.prod(sizes)) if len(sizes) > 1 else model.num_states


def _graph_belief(model, belief):
    """The belief over the graph's states: the row itself, or with several factors the product of its blocks."""
    sizes = tuple(getattr(model, "factor_sizes", ()))
    if len(sizes) <= 1:
        return belief
    belief = np.asarray(belief, dtype=np.float64)
    if belief.shape != (sum(sizes),):
        raise ValueError(f"belief must have shape ({sum(sizes)},) (factors {sizes} side by side), got {belief.shape}")
    joint = np.ones(())
    for block in np.split(belief, np.cumsum(sizes)[:-1]):
        joint = np.multiply.outer(joint, block)
    return joint.ravel()


def _checked_belief(belief, n: int) -> np.ndarray:
    belief = np.asarray(belief, dtype=np.float64)
    if belief.shape != (n,):
        raise ValueError(f"belief must have shape ({n},), got {belief.shape}")
    if np.isnan(belief).any() or (belief < 0).any() or belief.sum() <= 0:
        raise ValueError("belief must be non-negative, not NaN, and not all zero")
    return belief


def _checked_graph(graph, num_actions: int, n: int):
    """The graph as a dense ``(num_actions, n, n)`` float64 array, or, given as ``num_actions`` sparse
    ``(n, n)`` matrices, as a list of CSC float64 matrices (columns are what the backtrace reads)."""
    if isinstance(graph, (list, tuple)) and graph and all(sparse.issparse(g) for g in graph):
        if len(graph) != num_actions or any(g.shape != (n, n) for g in graph):
            raise ValueError(f"transition_graph as sparse matrices must be {num_actions} of shape {(n, n)}, "
                             f"got {len(graph)} of shapes {sorted({g.shape for g in graph})}")
        graph = [sparse.csc_matrix(g, dtype=np.float64) for g in graph]
        if any(not np.isfinite(g.data).all() or (g.data < 0).any() for g in graph):
            raise ValueError("transition_graph must be finite and non-negative")
        return graph
    graph = np.asarray(graph, dtype=np.float64)
    if graph.shape != (num_actions, n, n):
        raise ValueError(f"transition_graph must have shape (num_actions, N, N) = {(num_actions, n, n)}, "
                         f"got {graph.shape}")
    if not np.isfinite(graph).all() or (graph < 0).any():
        raise ValueError("transition_graph must be finite and non-negative")
    return graph


def _best_moves(graph, mask: np.ndarray, n: int):
    """``max_a T[a, prev, next]`` over the actions of ``mask`` (zeros when none), dense or sparse as ``graph``."""
    if isinstance(graph, np.ndarray):
        return graph[mask].max(axis=0) if mask.any() else np.zeros((n, n))
    chosen = [graph[a] for a in np.flatnonzero(mask)]
    return functools.reduce(lambda u, v: u.maximum(v), chosen).tocsc() if chosen else sparse.csc_matrix((n, n))


def _max_step(best, message: np.ndarray) -> np.ndarray:
    """``max_i message[i] best[i, j]``: the max-product contraction, on a sparse ``best`` over its stored
    entries (the others are 0, and every product is >= 0, so the maximum is the same)."""
    if isinstance(best, np.ndarray):
        return contract(best[None], [message[None], None], keep=1, semiring=MAX)[0]
    products = best.data * message[best.indices]  # CSC: best.indices are the rows
    out = np.zeros(best.shape[1])
    filled = np.flatnonzero(np.diff(best.indptr))
    if filled.size:
        out[filled] = np.maximum.reduceat(products, best.indptr[filled])
    return out


def _into(graph, state: int) -> np.ndarray:
    """``(num_actions, N)``: ``T[a, prev, state]``, the column of ``state`` of every action."""
    if isinstance(graph, np.ndarray):
        return graph[:, :, state]
    return np.stack([g[:, state].toarray().ravel() for g in graph])
