"""Sophisticated inference: expected free energy recursed over predicted observations (pymdp's ``planning.si``).

The search tree alternates two kinds of node:

- an *observation node* holds a belief (the root: the current belief; below it: the posterior after an
  imagined observation);
- a *policy node* holds the belief predicted under one action from its parent and that step's ``neg_efe``
  ``G`` (the model's :meth:`score`); its children are the observations it predicts.

A node's value is defined bottom-up. A leaf observation node is worth 0. For an observation node, each
action ``a`` gets

    Q(a) = G(a) + sum_o p(o | a) V(o)      over the observation children o of a's policy node,

or ``-prune_penalty`` when ``a`` was pruned or its policy node has no observation child (a dead end); then
``q = softmax(gamma Q)`` and the node's value is ``V = q . Q`` (its ``neg_efe``). The root's ``q`` is the
policy posterior over first actions.

The observations of a policy node are the joint outcomes of the modalities, each modality's outcomes
ordered by falling probability (``top_k`` of them, renormalised), with ``p(o)`` the product over the
modalities (the modalities' predicted outcomes taken as independent, as pymdp does); a joint outcome is
kept when ``p(o) > observation_prune_threshold``, and at most ``max_branching`` of them are kept (the first
in that order). ``p(o)`` is not renormalised after pruning.

The tree grows one depth at a time, as pymdp's does:

1. every live observation node of the deepest depth is expanded under every action; an action becomes a
   policy node when its one-step ``softmax(gamma G) > policy_prune_threshold``, and then grows its
   observation children (posteriors by the model's :meth:`infer_states` from the predicted belief);
2. if the tree would then hold more than ``node_budget`` nodes (root, policy and observation nodes,
   counting the observation branches that ``max_branching`` cuts), the depth is not added and the search
   stops;
3. backward pass from that depth to the root: every observation node's ``Q``, ``q`` and ``V`` are
   recomputed, and every action whose ``q < policy_prune_threshold`` is pruned for good (its subtree
   goes, and from then on it counts ``-prune_penalty``);
4. the search stops after ``horizon`` passes, or once the root's policy entropy is at most
   ``entropy_stop_threshold``, or its value at least ``neg_efe_stop_threshold``. A pass with nothing to
   expand (every branch pruned or a dead end) still runs its backward pass, as pymdp's does; since
   pruning is for good, such a pass can change the values (what the last pass pruned counts
   ``-prune_penalty`` from then on).

Differences from pymdp 1.0.4's ``si_policy_search``, by design: the budget is counted in nodes
(pymdp's ``max_nodes`` is ``node_budget + 2``: its arrays keep one slot spare and it stops at ``used <
max_nodes - 1``); the softmax runs over the model's actions (pymdp's over ``max_branching`` slots, the unused
ones at ``-prune_penalty``, which weighs ``exp(-gamma (prune_penalty + Q))`` and vanishes for gamma of order
1); ``max_branching`` bounds observation branches only (pymdp needs ``num_actions <= max_branching``);
node reuse by KL divergence (pymdp's ``kl_threshold``, off by default) is not done. pymdp stores
``p(o)`` (and ``q``) in float32; here the tree is kept in the model's ``dtype`` when it states one (a
:class:`~models.pomdp.planning_model.POMDPPlanningModel` of a float32 POMDP: float32), else the belief's.

The model is seen through :class:`ObservationModel` (a :class:`~planners.protocol.PlanningModel` that
also predicts observations and infers states from them, e.g.
:class:`~models.pomdp.planning_model.POMDPPlanningModel`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .protocol import Plan, check_plan_inputs
from .selection import choose


@runtime_checkable
class ObservationModel(Protocol):
    """What the sophisticated-inference planner sees of a model (beliefs as in :mod:`planners.protocol`)."""

    num_states: int
    num_actions: int
    num_obs: tuple[int, ...]

    def predict_states(self, beliefs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, num_states)`` beliefs and ``(N,)`` actions -> ``(N, num_states)`` predicted beliefs."""
        ...

    def predict_outcomes(self, beliefs: np.ndarray):
        """The predicted outcomes of ``(N, num_states)`` beliefs, in a form :meth:`score` accepts."""
        ...

    def score(self, beliefs: np.ndarray, outcomes) -> np.ndarray:
        """One step's ``neg_efe`` of predicted beliefs, ``(N,)``."""
        ...

    def predict_observations(self, beliefs: np.ndarray) -> list[np.ndarray]:
        """``q(o_m)`` of ``(N, num_states)`` beliefs, one ``(N, num_obs[m])`` array per modality."""
        ...

    def infer_states(self, beliefs: np.ndarray, observations: np.ndarray) -> np.ndarray:
        """Posteriors ``(N, num_states)`` from priors ``(N, num_states)`` and outcomes ``(N, num_modalities)``."""
        ...


@dataclass(eq=False)
class ObservationNode:
    """The root or an imagined observation (module docstring).

    Attributes:
        belief: ``(num_states,)`` the belief at this node (a posterior below the root).
        observation: ``(num_modalities,)`` the imagined outcome, or None at the root.
        depth: steps from the root.
        children: ``num_actions`` policy nodes once expanded (None where an action is pruned), else empty.
        action_values: ``(num_actions,)`` ``Q`` of the last backward pass (``-prune_penalty`` where pruned).
        policy_posterior: ``(num_actions,)`` ``q = softmax(gamma Q)``.
        neg_efe: ``V = q . Q`` (0 for a leaf).
    """

    belief: np.ndarray
    observation: tuple[int, ...] | None
    depth: int
    children: list["PolicyNode | None"] = field(default_factory=list)
    action_values: np.ndarray | None = None
    policy_posterior: np.ndarray | None = None
    neg_efe: float | np.floating = 0.0


@dataclass(eq=False)
class PolicyNode:
    """An action taken from an observation node (module docstring).

    Attributes:
        action: the (joint) action.
        belief: ``(num_states,)`` the predicted belief.
        neg_efe: ``G``, this step's ``neg_efe``.
        children: the observation nodes kept.
        probabilities: ``(len(children),)`` their ``p(o | a)``.
    """

    action: int
    belief: np.ndarray
    neg_efe: float
    children: list[ObservationNode]
    probabilities: np.ndarray


@dataclass(frozen=True)
class SearchTree:
    """A finished search.

    Attributes:
        root: the root :class:`ObservationNode`.
        depth: how many passes ran (the deepest node is at most this deep).
        num_nodes: the nodes the tree holds (root, policy and observation nodes).
    """

    root: ObservationNode
    depth: int
    num_nodes: int


class SophisticatedPlanner:
    """Chooses an action by sophisticated inference (module docstring).

    The defaults are pymdp 1.0.4's ``si_policy_search``'s (``node_budget`` 4998 is its ``max_nodes``
    5000); ``alpha`` is the final draw's, as in this library's other planners.

    Args:
        horizon: the most depths (>= 1).
        node_budget: the most nodes the tree may hold (>= 1).
        max_branching: the most observation children of a policy node (>= 1).
        policy_prune_threshold, observation_prune_threshold: in [0, 1).
        entropy_stop_threshold: stop once the root's policy entropy (nats) is at most this.
        neg_efe_stop_threshold: stop once the root's value is at least this.
        prune_penalty: the value of a pruned action or a dead end (> 0).
        gamma: policy precision in every node's softmax.
        alpha: action precision of the final choice, ``P(a) ~ q(a) ** alpha``.
        top_k: outcomes per modality considered (>= 1).
    """

    def __init__(self, horizon: int = 5, node_budget: int = 4998, max_branching: int = 10,
                 policy_prune_threshold: float = 1 / 16, observation_prune_threshold: float = 1 / 16,
                 entropy_stop_threshold: float = 0.5, neg_efe_stop_threshold: float = 1e10,
                 prune_penalty: float = 512.0, gamma: float = 1.0, alpha: float = 16.0, top_k: int = 10000):
        self.horizon = _int_at_least(horizon, 1, "horizon")
        self.node_budget = _int_at_least(node_budget, 1, "node_budget")
        self.max_branching = _int_at_least(max_branching, 1, "max_branching")
        self.top_k = _int_at_least(top_k, 1, "top_k")
        for name, value in (("policy_prune_threshold", policy_prune_threshold),
                            ("observation_prune_threshold", observation_prune_threshold)):
            if not 0 <= value < 1:
                raise ValueError(f"{name} must be in [0, 1), got {value!r}")
        if not prune_penalty > 0:
            raise ValueError(f"prune_penalty must be > 0, got {prune_penalty!r}")
        for name, value in (("gamma", gamma), ("alpha", alpha), ("entropy_stop_threshold", entropy_stop_threshold),
                            ("neg_efe_stop_threshold", neg_efe_stop_threshold)):
            if not np.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        self.policy_prune_threshold = float(policy_prune_threshold)
        self.observation_prune_threshold = float(observation_prune_threshold)
        self.entropy_stop_threshold = float(entropy_stop_threshold)
        self.neg_efe_stop_threshold = float(neg_efe_stop_threshold)
        self.prune_penalty = float(prune_penalty)
        self.gamma = float(gamma)
        self.alpha = float(alpha)

    def plan(self, model: ObservationModel, belief: np.ndarray, allowed: np.ndarray,
             rng: np.random.Generator) -> Plan:
        """The action drawn from the root's policy posterior, restricted to ``allowed``."""
        belief, allowed = check_plan_inputs(model, belief, allowed)
        tree = self.search(model, belief)
        actions = np.arange(model.num_actions)
        return choose(tree.root.action_values, actions, allowed, self.gamma, self.alpha, rng, tree.num_nodes)

    def search(self, model: ObservationModel, belief: np.ndarray) -> SearchTree:
        """The tree grown from ``belief`` ``(num_states,)`` (module docstring)."""
        if not isinstance(model, ObservationModel):
            raise TypeError(f"{type(model).__name__} does not predict observations and infer states from them "
                            f"(planners.sophisticated.ObservationModel)")
        belief = np.asarray(belief)
        belief = belief.astype(getattr(model, "dtype", belief.dtype), copy=False)
        root = ObservationNode(belief, None, 0, neg_efe=belief.dtype.type(0))
        frontier, num_nodes, depth = [root], 1, 0
        while depth < self.horizon:
            pending, new_nodes = self._expand(model, frontier) if frontier else ([], 0)
            if num_nodes + new_nodes > self.node_budget:
                break
            self._attach(model, frontier, pending)
            num_nodes = self._backward(root, depth)
            depth += 1
            if self._stops(root):
                break
            frontier = [o for o in _observation_nodes(root) if o.depth == depth]
        if root.action_values is None:
            raise ValueError(f"node_budget={self.node_budget} cannot hold the root's first expansion")
        return SearchTree(root, depth, num_nodes)

    # --- the steps of a depth ------------------------------------------------------------------------------

    def _expand(self, model: ObservationModel, frontier: list[ObservationNode]) -> tuple[list[tuple], int]:
        """The policy and observation children of every frontier node, not yet attached; and how many
        nodes they are (with the observation branches ``max_branching`` cuts).

        Returns:
            One ``(frontier index, action, predicted belief, G, outcomes (C, M), p(o) (C,))`` per policy
            node, and the count.
        """
        num_actions = model.num_actions
        beliefs = np.stack([node.belief for node in frontier])
        parents = np.repeat(np.arange(len(frontier)), num_actions)
        actions = np.tile(np.arange(num_actions), len(frontier))
        predicted = model.predict_states(beliefs[parents], actions)
        scores = np.asarray(model.score(predicted, model.predict_outcomes(predicted)))
        q = _softmax(scores.dtype.type(self.gamma) * scores.reshape(len(frontier), num_actions))
        kept = np.flatnonzero(q.ravel() > self.policy_prune_threshold)
        observations = model.predict_observations(predicted[kept]) if kept.size else []
        pending, new_nodes = [], kept.size
        for row, k in enumerate(kept):
            combos, probabilities = branch_probabilities([o[row] for o in observations], self.top_k)
            above = np.flatnonzero(probabilities > self.observation_prune_threshold)
            new_nodes += above.size
            above = above[: self.max_branching]
            pending.append((parents[k], int(actions[k]), predicted[k], scores[k], combos[above],
                            probabilities[above]))
        return pending, int(new_nodes)

    def _attach(self, model: ObservationModel, frontier: list[ObservationNode], pending: list[tuple]) -> None:
        """Infer the observation nodes' posteriors and hang the new nodes under the frontier."""
        for node in frontier:
            node.children = [None] * model.num_actions
        if not pending:
            return
        priors = np.concatenate([np.repeat(p[2][None], len(p[4]), axis=0) for p in pending])
        outcomes = np.concatenate([p[4] for p in pending])
        posteriors = model.infer_states(priors, outcomes) if len(outcomes) else priors
        start = 0
        for parent, action, belief, score, combos, probabilities in pending:
            node = frontier[parent]
            children = [ObservationNode(posteriors[start + i], tuple(int(x) for x in combos[i]), node.depth + 1,
                                        neg_efe=posteriors.dtype.type(0)) for i in range(len(combos))]
            start += len(combos)
            node.children[action] = PolicyNode(action, belief, score, children, probabilities)

    def _backward(self, root: ObservationNode, depth: int) -> int:
        """Recompute ``Q``, ``q`` and ``V`` from ``depth`` up to the root, pruning; the nodes then held."""
        by_depth: dict[int, list[ObservationNode]] = {}
        for node in _observation_nodes(root):
            by_depth.setdefault(node.depth, []).append(node)
        for d in range(depth, -1, -1):
            for node in by_depth.get(d, []):
                dtype = node.belief.dtype
                values = np.full(len(node.children), -self.prune_penalty, dtype=dtype)
                for a, policy in enumerate(node.children):
                    if policy is not None and policy.children:
                        child_values = np.array([c.neg_efe for c in policy.children], dtype=dtype)
                        values[a] = policy.neg_efe + np.dot(policy.probabilities, child_values)
                q = _softmax(dtype.type(self.gamma) * values)
                node.action_values, node.policy_posterior = values, q
                node.neg_efe = np.dot(q, values)
                node.children = [None if q[a] < self.policy_prune_threshold else p for a, p in enumerate(node.children)]
        return _count(root)

    def _stops(self, root: ObservationNode) -> bool:
        q = root.policy_posterior
        entropy = -float(np.sum(q[q > 0] * np.log(q[q > 0])))
        return entropy <= self.entropy_stop_threshold or root.neg_efe >= self.neg_efe_stop_threshold


def branch_probabilities(predicted: list[np.ndarray], top_k: int) -> tuple[np.ndarray, np.ndarray]:
    """The joint outcomes a policy node branches on and their probabilities (module docstring).

    Args:
        predicted: ``q(o_m)``, one ``(num_obs[m],)`` array per modality.
        top_k: outcomes per modality kept (the most probable; ties by index), then renormalised.

    Returns:
        ``(C, num_modalities)`` outcome indices (the first modality slowest, each modality's outcomes by
        falling probability) and their ``(C,)`` probabilities, the product over modalities.
    """
    orders, probabilities = [], []
    for q in predicted:
        order = np.argsort(-q, kind="stable")[:top_k]
        orders.append(order)
        probabilities.append(q[order] / q[order].sum())
    combos = np.array(list(itertools.product(*orders)), dtype=np.int64).reshape(-1, len(predicted))
    joint = np.ones(combos.shape[0], dtype=predicted[0].dtype)
    grids = np.meshgrid(*probabilities, indexing="ij")
    for grid in grids:
        joint = joint * grid.ravel()
    return combos, joint


def _softmax(x: np.ndarray) -> np.ndarray:
    """Softmax over the last axis."""
    e = np.exp(x - x.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


def _observation_nodes(root: ObservationNode):
    """Every observation node reachable from ``root`` (through unpruned actions), root first."""
    stack = [root]
    while stack:
        node = stack.pop()
        yield node
        for policy in node.children:
            if policy is not None:
                stack.extend(policy.children)


def _count(root: ObservationNode) -> int:
    """Nodes held: observation nodes and the policy nodes of unpruned actions."""
    return sum(1 + sum(p is not None for p in node.children) for node in _observation_nodes(root))


def _int_at_least(value, low: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an int >= {low}, got {value!r}")
    return int(value)
