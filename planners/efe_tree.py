"""Expected free energy by a tree search over action sequences: shared prefixes, pruned, within a node budget.

The tree grows one level (one step) at a time; a level is predicted and scored in one batch through the
model's protocol (:class:`~planners.protocol.PlanningModel`), so a prefix is evaluated once for all the
sequences that share it.

Useless sequences are never expanded:

- a move followed by its reverse (``model.reverse_actions``);
- anything after STAY (``model.stay_action``, the identity): STAY only pads, so every node is also the policy
  "this prefix, then STAY to the horizon", whose value is its prefix's plus ``(depth - d)`` times its last
  step's score (the belief no longer changes);
- a move the model predicts to leave the belief as it is (total variation below ``blocked_tolerance``): it is
  STAY under another name, and its parent's padded policy already stands for it.

Pruning: after each level only the children whose padded value is within ``prune_margin`` (nats of
``neg_efe``) of the level's best are expanded further, at most ``node_budget // depth`` of them, best first.

Without a STAY identity (``model.stay_action is None``) the policies are the full-depth sequences only.
"""

from __future__ import annotations

import numpy as np

from .efe_policies import expand
from .protocol import Plan, PlanningModel, check_plan_inputs
from .selection import choose


class TreeSearchPlanner:
    """Chooses an action by expected free energy over a searched tree of action sequences.

    Args:
        depth: the horizon, steps per policy (>= 1).
        node_budget: the most beliefs predicted and scored per decision (>= depth).
        prune_margin: a child further than this below the best padded value of its level is not expanded.
        blocked_tolerance: total variation under which a move counts as blocked (not expanded).
        gamma: policy precision, ``q(pi) = softmax(gamma * neg_efe)``.
        alpha: action precision, ``P(a) ~ m(a) ** alpha``.
    """

    def __init__(self, depth: int = 6, node_budget: int = 2048, prune_margin: float = 4.0,
                 blocked_tolerance: float = 1e-3, gamma: float = 16.0, alpha: float = 16.0):
        if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or depth < 1:
            raise ValueError(f"depth must be an int >= 1, got {depth!r}")
        if not isinstance(node_budget, (int, np.integer)) or node_budget < depth:
            raise ValueError(f"node_budget must be an int >= depth ({depth}), got {node_budget!r}")
        if not prune_margin > 0:
            raise ValueError(f"prune_margin must be > 0, got {prune_margin!r}")
        if not 0 <= blocked_tolerance < 1:
            raise ValueError(f"blocked_tolerance must be in [0, 1), got {blocked_tolerance!r}")
        self.depth = int(depth)
        self.node_budget = int(node_budget)
        self.prune_margin = float(prune_margin)
        self.blocked_tolerance = float(blocked_tolerance)
        self.gamma = float(gamma)
        self.alpha = float(alpha)

    def search(self, model: PlanningModel, belief: np.ndarray,
               allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Score the tree from ``belief``.

        Returns:
            ``neg_efe`` ``(P,)`` and ``first_actions`` ``(P,)`` of the policies found, their actions
            ``(P, depth)`` (STAY-padded; -1 past the end when there is no STAY), and the nodes evaluated.
        """
        stay = model.stay_action
        reverse = np.asarray(model.reverse_actions, dtype=np.int64)
        moves = np.array([a for a in range(model.num_actions) if a != stay], dtype=np.int64)
        beam = max(1, self.node_budget // self.depth)
        pad = -1 if stay is None else stay

        root = belief[None, :]
        root_score = float(model.score(root, model.predict_outcomes(root))[0]) if stay is not None else 0.0
        values, firsts, sequences = [], [], []
        if stay is not None:
            values.append(np.array([self.depth * root_score]))
            firsts.append(np.array([stay]))
            sequences.append(np.full((1, self.depth), stay))

        beliefs, scores = root, np.array([root_score])
        cumulative = np.zeros(1)
        paths = np.zeros((1, 0), dtype=np.int64)
        used = 0
        for d in range(1, self.depth + 1):
            parents = np.repeat(np.arange(beliefs.shape[0]), moves.size)
            actions = np.tile(moves, beliefs.shape[0])
            if d == 1:
                keep = allowed[actions]
            else:
                last = paths[parents, -1]
                keep = reverse[last] != actions
            parents, actions = parents[keep], actions[keep]
            room = self.node_budget - used
            if parents.size > room:
                parents, actions = parents[:room], actions[:room]
            if parents.size == 0:
                break
            children, child_scores = expand(model, beliefs, scores, lambda: root_score, parents, actions)
            used += parents.size
            if stay is not None:
                moved = 0.5 * np.abs(children - beliefs[parents]).sum(axis=1) >= self.blocked_tolerance
                parents, actions = parents[moved], actions[moved]
                children, child_scores = children[moved], child_scores[moved]
            child_cumulative = cumulative[parents] + child_scores
            child_paths = np.concatenate([paths[parents], actions[:, None]], axis=1)
            padded = child_cumulative + (self.depth - d) * child_scores if stay is not None else child_cumulative
            if stay is not None or d == self.depth:
                values.append(padded)
                firsts.append(child_paths[:, 0])
                sequences.append(np.concatenate(
                    [child_paths, np.full((child_paths.shape[0], self.depth - d), pad)], axis=1))
            if d == self.depth or padded.size == 0:
                break
            order = np.argsort(-padded, kind="stable")
            order = order[padded[order] >= padded[order[0]] - self.prune_margin][:beam]
            beliefs, scores = children[order], child_scores[order]
            cumulative, paths = child_cumulative[order], child_paths[order]
        if not values:
            raise ValueError("no policy could be formed: no allowed action")
        return np.concatenate(values), np.concatenate(firsts), np.concatenate(sequences), used

    def plan(self, model: PlanningModel, belief: np.ndarray, allowed: np.ndarray,
             rng: np.random.Generator) -> Plan:
        belief, allowed = check_plan_inputs(model, belief, allowed)
        neg_efe, firsts, _, used = self.search(model, belief, allowed)
        return choose(neg_efe, firsts, allowed, self.gamma, self.alpha, rng, used)
