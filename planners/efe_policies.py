"""Expected free energy over a fixed set of policies, each shared prefix predicted and scored once.

The paper's set (docs/paper_agent.md section 3): paths of length ``L`` with at most one turn, toward the four
``(+-L, +-L)`` corners, every prefix also padded with STAY, plus all-STAY: ``4 L**2 + 1`` policies (145 for
``L = 6``). A move is never followed by its reverse, and STAY is only ever padding.

``neg_efe(pi) = sum_{t=1..L} score(q(s_t | pi))`` where ``q(s_t | pi)`` is predicted from the current belief
by the model (:class:`~planners.protocol.PlanningModel`); the prefixes form a tree, evaluated level by level
in one batch per level, so a policy costs only its unshared suffix.
"""

from __future__ import annotations

import numpy as np

from .prefix_tree import PrefixTree
from .protocol import Plan, PlanningModel, check_plan_inputs
from .selection import choose

LEFT, RIGHT, UP, DOWN, STAY = 0, 1, 2, 3, 4
"""The action order of the room worlds."""


def corner_policies(length: int = 6, moves: tuple[int, int, int, int] = (LEFT, RIGHT, UP, DOWN),
                    stay: int = STAY) -> np.ndarray:
    """The paper's policies, ``(4 * length**2 + 1, length)`` ints, all-STAY first.

    Every sequence ``x^i y^j STAY^(length - i - j)`` with ``x`` a move, ``y`` a move perpendicular to it,
    ``i >= 1``, ``j >= 0``, ``i + j <= length``, and the all-STAY sequence. ``moves`` gives (LEFT, RIGHT, UP,
    DOWN): LEFT/RIGHT are one axis, UP/DOWN the other.
    """
    if isinstance(length, bool) or not isinstance(length, (int, np.integer)) or length < 1:
        raise ValueError(f"length must be an int >= 1, got {length!r}")
    left, right, up, down = moves
    perpendicular = {left: (up, down), right: (up, down), up: (left, right), down: (left, right)}
    policies = [[stay] * length]
    for x in moves:
        for i in range(1, length + 1):
            policies.append([x] * i + [stay] * (length - i))
        for y in perpendicular[x]:
            for i in range(1, length):
                for j in range(1, length - i + 1):
                    policies.append([x] * i + [y] * j + [stay] * (length - i - j))
    return np.array(policies, dtype=np.int64)


def expand(model: PlanningModel, beliefs: np.ndarray, scores: np.ndarray | None, root_score,
           parents: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predict and score one level of nodes: the children ``(parents[i], actions[i])`` of ``beliefs``.

    A STAY child (when the model's STAY is the identity) copies its parent's belief and score instead of
    predicting; ``scores`` are the parents' scores (``None`` at the root, whose score ``root_score()`` is then
    computed only if needed).

    Returns:
        ``(N, num_states)`` child beliefs and ``(N,)`` child scores.
    """
    stay = np.zeros(actions.size, dtype=bool) if model.stay_action is None else actions == model.stay_action
    move = ~stay
    children = np.empty((actions.size, beliefs.shape[1]))
    child_scores = np.empty(actions.size)
    if move.any():
        predicted = model.predict_states(beliefs[parents[move]], actions[move])
        children[move] = predicted
        child_scores[move] = model.score(predicted, model.predict_outcomes(predicted))
    if stay.any():
        children[stay] = beliefs[parents[stay]]
        child_scores[stay] = root_score() if scores is None else scores[parents[stay]]
    return children, child_scores


def policy_neg_efe(model: PlanningModel, belief: np.ndarray, tree: PrefixTree) -> np.ndarray:
    """``neg_efe`` of every policy of ``tree`` from ``belief`` ``(num_states,)``: ``(P,)``."""
    root = belief[None, :]
    beliefs, scores = root, None
    cache: dict[str, float] = {}

    def root_score() -> float:
        if "root" not in cache:
            cache["root"] = float(model.score(root, model.predict_outcomes(root))[0])
        return cache["root"]

    total = np.zeros(tree.nodes[0].size)
    for parents, actions, nodes in zip(tree.parents, tree.actions, tree.nodes):
        beliefs, scores = expand(model, beliefs, scores, root_score, parents, actions)
        total += scores[nodes]
    return total


class PolicySetPlanner:
    """Chooses an action by expected free energy over a fixed policy set.

    The set is always the caller's: :meth:`room_corners` is the paper's 145 for the room worlds' action
    order; any other model gives its own (``construct_policies(num_controls, L)`` for every sequence of
    a POMDP).

    Args:
        policies: ``(P, L)`` action sequences (joint actions, for a model of several factors), or pymdp's
            ``(P, L, F)``: ``(P, L, 1)`` is a ``(P, L)`` set; with ``F > 1`` each step's ``F`` actions are
            turned into the model's joint action when planning (``model.action_index``, a model stating
            ``factor_sizes`` of ``F`` factors).
        gamma: policy precision, ``q(pi) = softmax(gamma * neg_efe)``.
        alpha: action precision, ``P(a) ~ m(a) ** alpha``.
    """

    def __init__(self, policies: np.ndarray, gamma: float = 16.0, alpha: float = 16.0):
        self.policies = _checked_policies(policies)
        self.tree = PrefixTree.from_policies(self.policies) if self.policies.ndim == 2 else None
        self.gamma = float(gamma)
        self.alpha = float(alpha)
        self._joint: tuple[tuple, np.ndarray, PrefixTree] | None = None

    @classmethod
    def room_corners(cls, length: int = 6, gamma: float = 16.0, alpha: float = 16.0) -> "PolicySetPlanner":
        """The paper's set for the room worlds (:func:`corner_policies`, ``4 length**2 + 1`` policies over
        LEFT, RIGHT, UP, DOWN, STAY = 0..4)."""
        return cls(corner_policies(length), gamma=gamma, alpha=alpha)

    def neg_efe(self, model: PlanningModel, belief: np.ndarray) -> np.ndarray:
        """``(P,)`` negative expected free energy of every policy."""
        return policy_neg_efe(model, belief, self._sequences(model)[1])

    def plan(self, model: PlanningModel, belief: np.ndarray, allowed: np.ndarray,
             rng: np.random.Generator, log_prior: np.ndarray | None = None) -> Plan:
        """Choose an action; ``log_prior`` ``(P,)`` is added to ``gamma * neg_efe`` in ``q(pi)`` (pymdp's
        ``ln E``, or ``-F`` of per-policy MMP)."""
        belief, allowed = check_plan_inputs(model, belief, allowed)
        sequences, tree = self._sequences(model)
        if sequences.max() >= model.num_actions:
            raise ValueError(f"policies use action {sequences.max()}, the model has {model.num_actions}")
        neg_efe = policy_neg_efe(model, belief, tree)
        return choose(neg_efe, sequences[:, 0], allowed, self.gamma, self.alpha, rng, tree.num_nodes, log_prior)

    def _sequences(self, model: PlanningModel) -> tuple[np.ndarray, PrefixTree]:
        """The ``(P, L)`` sequences of (joint) actions the model takes, and their prefix tree."""
        if self.tree is not None:
            return self.policies, self.tree
        num_factors = self.policies.shape[2]
        sizes = getattr(model, "factor_sizes", None)
        if sizes is None or len(sizes) != num_factors or not hasattr(model, "action_index") \
                or not hasattr(model, "num_controls"):
            raise ValueError(f"policies have {num_factors} factors per step; the model must state factor_sizes of "
                             f"{num_factors} factors, num_controls and action_index (a POMDPPlanningModel of a {num_factors}-factor "
                             f"POMDP), got {type(model).__name__} with factor_sizes={sizes}")
        key = tuple(int(u) for u in model.num_controls)
        if self._joint is None or self._joint[0] != key:
            for f, u in enumerate(key):
                if self.policies[:, :, f].max() >= u:
                    raise ValueError(f"policies use action {self.policies[:, :, f].max()} of factor {f}, "
                                     f"which has {u} actions")
            joint = np.asarray(model.action_index(self.policies), dtype=np.int64)
            self._joint = (key, joint, PrefixTree.from_policies(joint))
        return self._joint[1], self._joint[2]


def _checked_policies(policies) -> np.ndarray:
    """``policies`` as non-negative int64, ``(P, L)`` (also from ``(P, L, 1)``) or ``(P, L, F)``, or a clear error."""
    if policies is None:
        raise TypeError("policies is required: give the policy set (PolicySetPlanner.room_corners() is the "
                        "paper's for the room worlds)")
    array = np.asarray(policies)
    if not np.issubdtype(array.dtype, np.integer):
        raise TypeError(f"policies must hold integer actions, got dtype {array.dtype}")
    if array.ndim == 3 and array.shape[2] == 1:
        array = array[:, :, 0]
    if array.ndim not in (2, 3) or 0 in array.shape:
        raise ValueError(f"policies must have shape (num_policies, policy_len) or pymdp's (num_policies, policy_len, "
                         f"num_factors), got {np.shape(policies)}")
    if array.min() < 0:
        raise ValueError(f"policies must hold actions >= 0, got {array.min()}")
    return array.astype(np.int64, copy=False)
