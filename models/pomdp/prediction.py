"""Prediction: next states under actions, and outcomes of states, for a batch of beliefs.

Beliefs are one array per state factor, ``(N, num_states[f])``, each row a distribution (linear space);
row ``i`` of every factor together is the mean-field belief ``prod_f q_i(s_f)``.

- next states: ``q(s_f,t+1) = sum B[f][:, parents..., a_f] prod_{d in B_dependencies[f]} q(s_d,t)``;
- outcomes: ``q(o_m) = sum A[m][:, deps...] prod_{d in A_dependencies[m]} q(s_d)``.

Both are contractions of the model's tables with the beliefs through :func:`factorgraph.kernel.contract`.
"""

from __future__ import annotations

import numpy as np

from aifgraph.factorgraph.kernel import contract



def expand(transitions, beliefs: list[np.ndarray], novelty: bool = False) -> list[np.ndarray]:
    """Predict every factor's next state under every one of its actions.

    Args:
        transitions: the model's :class:`~models.pomdp.tables.TransitionTables`.
        beliefs: one ``(N, num_states[f])`` array per factor.
        novelty: also return ``W_f[..., a] q(s)`` (needs ``pB``).

    Returns:
        One array per factor ``f``, ``(N, num_controls[f], r)``: ``[..., :num_states[f]]`` is
        ``q(s_f,t+1)`` under action ``a``; with ``novelty`` (``r = 2 num_states[f]``) the rest is
        ``W_f[..., a]`` contracted with the parents' beliefs.
    """
    out = []
    for f, deps in enumerate(transitions.B_dependencies):
        table = transitions.table(f, novelty)
        predicted = contract(table.batched, [None] + [beliefs[d] for d in deps], keep=0)
        num_actions = transitions.B[f].shape[-1]
        out.append(predicted.reshape(predicted.shape[0], num_actions, -1))
    return out


def predict_states(transitions, beliefs: list[np.ndarray], actions: np.ndarray) -> list[np.ndarray]:
    """``q(s_t+1)`` for each belief under its own action (computed under every action, then picked).

    Args:
        transitions: the model's :class:`~models.pomdp.tables.TransitionTables`.
        beliefs: one ``(N, num_states[f])`` array per factor.
        actions: ``(N, num_factors)`` integer actions, ``actions[i, f]`` for factor ``f`` of belief ``i``.

    Returns:
        One ``(N, num_states[f])`` array per factor.
    """
    rows = np.arange(actions.shape[0])
    return [e[rows, actions[:, f]] for f, e in enumerate(expand(transitions, beliefs))]


def predict_obs(observations, beliefs: list[np.ndarray]) -> list[np.ndarray]:
    """``q(o_m)`` for every modality, one ``(N, num_obs[m])`` array each.

    Args:
        observations: the model's :class:`~models.pomdp.tables.ObservationTables`.
        beliefs: one ``(N, num_states[f])`` array per factor.
    """
    qo: list[np.ndarray | None] = [None] * len(observations.A)
    for group in observations.groups:
        out = contract(group.outcomes.batched, [None] + [beliefs[f] for f in group.factors], keep=0)
        for i, m in enumerate(group.modalities):
            qo[m] = out[:, group.offsets[i] : group.offsets[i + 1]]
    return qo
