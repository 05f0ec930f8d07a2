"""Expected free energy, one policy step at a time, for a batch of predicted beliefs.

Sign convention: pymdp's ``neg_efe`` (``G`` in the legacy agent), the negative expected free energy, so
that larger is better and the policy posterior is ``softmax(gamma * neg_efe + ln E)``. One step scores

    neg_efe_t = utility + state information gain + parameter information gain (novelty)

for predicted states ``q(s_t)`` (one belief per batch row) and predicted outcomes ``q(o_t) = A q(s_t)``;
a policy's ``neg_efe`` is the sum of its steps (:func:`policy_neg_efe`).

- utility: ``q(o) . C_t`` (``Conventions.utility == "raw"``) or ``q(o) . ln softmax(C_t)``.
- state information gain, per modality (both pymdp agents): ``sum_m H[q(o_m)] - E_q(s) H[A_m(.|s)]``;
  joint over outcomes (``states_info_gain="joint"``, the mutual information ``I(o_1, ..., o_M; s)``):
  ``H[q(o_1, ..., o_M)] - E_q(s) H[P(o_1, ..., o_M | s)]``. They differ when several modalities
  depend on the same states.
- novelty of ``pA``: ``sum_m q(o_m) . (W_m q(s))``; of ``pB``: ``sum_f q(s_f,t) . (W_f[..., a] q(s_t-1))``,
  where ``W`` is the Dirichlet weight of :func:`novelty_weights` (0 where the count is 0, as pymdp).

Every product of a table with beliefs goes through :func:`factorgraph.kernel.contract`, with the
batch of beliefs on the leading axis and the table offered as a batch of identical tables
(:class:`~models.pomdp.maths.SharedTable`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import digamma

from aifgraph.factorgraph.kernel import contract

from .conventions import Conventions, LogFloor
from .prediction import expand

STATES_INFO_GAINS = ("per_modality", "joint")


@dataclass(frozen=True)
class EFETerms:
    """Which terms of the expected free energy are scored (pymdp's ``use_*`` flags).

    Attributes:
        use_utility: expected utility (preference satisfaction).
        use_states_info_gain: state information gain (salience).
        use_param_info_gain: parameter information gain (novelty) of ``pA`` and ``pB``.
        states_info_gain: ``"per_modality"`` (pymdp) or ``"joint"`` (mutual information over the joint
            outcome of all modalities).
    """

    use_utility: bool = True
    use_states_info_gain: bool = True
    use_param_info_gain: bool = False
    states_info_gain: str = "per_modality"

    def __post_init__(self):
        if self.states_info_gain not in STATES_INFO_GAINS:
            raise ValueError(
                f"states_info_gain must be one of {STATES_INFO_GAINS}, got {self.states_info_gain!r}"
            )


def novelty_weights(counts: np.ndarray, conventions: Conventions) -> np.ndarray:
    """Dirichlet weight ``W`` of the parameter information gain, per entry of ``counts`` (axis 0 = event).

    ``"exact"`` (pymdp 1.0): ``ln a0 - ln a + psi(a + 1) - psi(a0 + 1)``; ``"inverse"`` (legacy
    ``spm_wnorm``): ``1/a - 1/a0``; ``a0`` is the column sum over axis 0. Both are 0 where the count is
    0, and counts are raised off 0 by ``conventions.log`` first, as pymdp does.
    """
    a = conventions.log.floor(counts)
    a0 = a.sum(axis=0)
    if conventions.novelty == "exact":
        a0 = conventions.log.floor(a0)
        weights = np.log(a0) - np.log(a) + digamma(a + 1.0) - digamma(a0 + 1.0)
    else:
        weights = 1.0 / a - 1.0 / a0
    return weights * (counts > 0)


def entropy_rows(table: np.ndarray, log: LogFloor, axes: int = 1) -> np.ndarray:
    """``-sum p log p`` over the first ``axes`` axes of ``table`` (conditional distributions)."""
    return -(table * log.log(table)).sum(axis=tuple(range(axes)))


def outcome_entropy(qo: np.ndarray, log: LogFloor) -> np.ndarray:
    """``H[q(o)] = -sum q(o) log q(o)`` per batch row, summed over the modalities side by side in ``qo``."""
    return -expected_log(qo, log)


def expected_log(q: np.ndarray, log: LogFloor) -> np.ndarray:
    """``sum q log q`` per batch row (the negative entropy)."""
    return np.einsum("ij,ij->i", q, log.log(q))


def states_info_gain(qo: np.ndarray, expected_ambiguity: np.ndarray, log: LogFloor) -> np.ndarray:
    """``H[q(o)] - E_q(s) H[P(o|s)]`` summed over modalities, per batch row.

    Args:
        qo: ``(N, K)`` predicted outcomes of one or several modalities side by side (each sums to 1).
        expected_ambiguity: ``(N,)`` ``sum_m E_q(s) H[A_m(.|s)]`` of the same modalities.
        log: the floor of ``log q(o)``.
    """
    return outcome_entropy(qo, log) - expected_ambiguity


def parameter_info_gain(q: np.ndarray, weighted: np.ndarray) -> np.ndarray:
    """``sum_k q_k (W q')_k`` per batch row: novelty given a predicted distribution and ``W`` applied to beliefs."""
    return np.einsum("ij,ij->i", q, weighted)


def score_beliefs(tables, qs: list[np.ndarray], t: int, terms: EFETerms) -> np.ndarray:
    """Utility, state information gain and ``pA`` novelty of predicted states, ``(N,)``.

    Each modality group costs one contraction of its scoring table
    (:meth:`~models.pomdp.tables.ObservationTables.scoring`): the outcome rows give ``q(o)``, the linear
    row gives utility minus expected ambiguity, the ``W`` rows the novelty's ``W q(s)``; what remains
    is the outcome entropy ``H[q(o)]`` and the novelty's product with ``q(o)``.

    Args:
        tables: the model's :class:`~models.pomdp.tables.ObservationTables`.
        qs: one ``(N, num_states[f])`` array per factor, each row normalised.
        t: policy step, selects row ``t`` of a time-varying ``C``.
        terms: which terms.
    """
    batch = qs[0].shape[0]
    novelty = terms.use_param_info_gain and tables.has_counts
    per_modality = terms.use_states_info_gain and terms.states_info_gain == "per_modality"
    log = tables.conventions.log
    total = np.zeros(batch, dtype=qs[0].dtype)
    if terms.use_utility or per_modality or novelty:
        for g, group in enumerate(tables.groups):
            table = tables.scoring(g, terms.use_utility, per_modality, novelty, t)
            out = contract(table.batched, [None] + [qs[f] for f in group.factors], keep=0)
            k = group.num_outcomes
            total = total + out[:, k]
            if per_modality:
                total -= expected_log(out[:, :k], log)
            if novelty:
                total += parameter_info_gain(out[:, :k], out[:, k + 1 :])
    if terms.use_states_info_gain and terms.states_info_gain == "joint":
        joint = tables.joint
        out = contract(joint.table.batched, [None] + [qs[f] for f in joint.factors], keep=0)
        total = total + states_info_gain(out[:, :-1], out[:, -1], log)
    return total


def step(
    observations,
    transitions,
    beliefs: list[np.ndarray],
    parents: np.ndarray,
    actions: np.ndarray,
    t: int,
    terms: EFETerms,
) -> tuple[list[np.ndarray], np.ndarray]:
    """One policy step for a batch: predict under the actions, then score the predictions.

    Args:
        observations, transitions: the model's :class:`~models.pomdp.tables.ObservationTables` and
            :class:`~models.pomdp.tables.TransitionTables`.
        beliefs: one ``(N, num_states[f])`` array per factor, the beliefs before the step.
        parents: ``(K,)`` which belief each of the ``K`` predictions starts from (a belief may be
            expanded under several actions).
        actions: ``(K, num_factors)`` the action of each prediction.
        t: the policy step (for a time-varying ``C``).
        terms: which terms.

    Returns:
        The ``K`` predicted beliefs (one ``(K, num_states[f])`` array per factor) and their ``neg_efe``
        for this step, ``(K,)``.
    """
    novelty = terms.use_param_info_gain and transitions.has_counts
    predicted, transition_novelty = [], []
    for f, e in enumerate(expand(transitions, beliefs, novelty)):
        rows = e[parents, actions[:, f]]
        n = transitions.B[f].shape[0]
        predicted.append(rows[:, :n])
        if novelty:
            transition_novelty.append(parameter_info_gain(rows[:, :n], rows[:, n:]))
    score = score_beliefs(observations, predicted, t, terms)
    for value in transition_novelty:
        score += value
    return predicted, score


def policy_neg_efe(observations, transitions, qs: list[np.ndarray], tree, terms: EFETerms) -> np.ndarray:
    """``neg_efe`` of every policy of ``tree``, ``(P,)``, each step scored once per shared prefix.

    Args:
        observations, transitions: the model's derived tables.
        qs: current beliefs, one ``(num_states[f],)`` array per factor.
        tree: a :class:`~planners.prefix_tree.PrefixTree` of ``(P, L, F)`` policies.
        terms: which terms.
    """
    beliefs = [q[None, :] for q in qs]
    for t in range(tree.policy_len):
        beliefs, score = step(observations, transitions, beliefs, tree.parents[t], tree.actions[t], t, terms)
        # a prefix's total is its own step plus its parent's total
        totals = score if t == 0 else score + totals[tree.parents[t]]
    return totals[tree.nodes[-1]]
