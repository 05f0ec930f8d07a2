"""Policies: construction, the prefix tree they are scored on, the policy posterior and action selection.

A policy array has pymdp's shape ``(num_policies, policy_len, num_factors)``: ``policies[p, t, f]`` is
the action of factor ``f`` at step ``t`` of policy ``p`` (0 for an uncontrolled factor).

Policies that share their first ``t`` actions predict the same beliefs for ``t`` steps, so they are
scored on a :class:`planners.prefix_tree.PrefixTree` (the policy-set structure planners and models share),
each step predicted and scored once per distinct prefix.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from .conventions import LogFloor
from .maths import softmax

MODES = ("marginal", "full")
SELECTIONS = ("deterministic", "stochastic")


def construct_policies(num_controls: Sequence[int], policy_len: int = 1) -> np.ndarray:
    """Every combination of actions over ``policy_len`` steps, in pymdp's order.

    Args:
        num_controls: number of actions of each factor (1 for an uncontrolled factor).
        policy_len: number of steps.

    Returns:
        ``(prod(num_controls) ** policy_len, policy_len, num_factors)`` int64; the last factor of the
        last step varies fastest (``pymdp.control.construct_policies``).

    pymdp's ``construct_policies(num_states, num_controls, policy_len)`` takes the states first; here
    ``construct_policies(num_controls, policy_len)`` is its result (the states do not change it).
    """
    if isinstance(policy_len, (bool, np.bool_)) or not isinstance(policy_len, (int, np.integer)):
        hint = (": the arguments are (num_controls, policy_len), not pymdp's (num_states, num_controls, "
                f"policy_len); for pymdp's construct_policies(num_states, {policy_len!r}) call "
                f"construct_policies({policy_len!r})") if isinstance(policy_len, (Sequence, np.ndarray)) else ""
        raise TypeError(f"policy_len must be an int, got {policy_len!r}{hint}")
    if policy_len < 1:
        raise ValueError(f"policy_len must be >= 1, got {policy_len}")
    if not isinstance(num_controls, (Sequence, np.ndarray)) or isinstance(num_controls, str):
        raise TypeError(f"num_controls must be a list of action counts, one per factor, got {num_controls!r}")
    num_controls = [int(u) for u in num_controls]
    if any(u < 1 for u in num_controls):
        raise ValueError(f"num_controls must all be >= 1, got {num_controls}")
    flat = np.array(list(itertools.product(*[range(u) for u in num_controls * policy_len])), dtype=np.int64)
    return flat.reshape(-1, policy_len, len(num_controls))


def check_policies(policies, num_controls: Sequence[int]) -> np.ndarray:
    """``policies`` as an int64 array ``(P, L, F)`` whose actions are in range, or a clear error."""
    array = np.asarray(policies)
    if not np.issubdtype(array.dtype, np.integer):
        raise TypeError(f"policies must hold integer actions, got dtype {array.dtype}")
    if array.ndim != 3 or array.shape[2] != len(num_controls) or array.shape[0] == 0 or array.shape[1] == 0:
        raise ValueError(
            f"policies must have shape (num_policies, policy_len, num_factors={len(num_controls)}), "
            f"got {array.shape}"
        )
    for f, u in enumerate(num_controls):
        column = array[:, :, f]
        if column.min() < 0 or column.max() >= u:
            bad = column.min() if column.min() < 0 else column.max()
            raise ValueError(f"policies has action {bad} for factor {f}, which has {u} actions (0..{u - 1})")
    return array.astype(np.int64, copy=False)


def policy_posterior(neg_efe: np.ndarray, gamma: float, E: np.ndarray | None, log: LogFloor) -> np.ndarray:
    """``q(pi) = softmax(gamma * neg_efe + ln E)``, ``(P,)``; a missing ``E`` is uniform."""
    logits = gamma * neg_efe
    if E is not None:
        logits = logits + log.log(E)
    return softmax(logits)


def action_marginals(q_pi: np.ndarray, policies: np.ndarray, num_controls: Sequence[int]) -> list[np.ndarray]:
    """Posterior over each factor's first action: ``sum`` of ``q(pi)`` over the policies that start with it."""
    first = policies[:, 0, :]
    marginals = []
    for f, u in enumerate(num_controls):
        m = np.bincount(first[:, f], weights=q_pi, minlength=u)
        marginals.append(m / m.sum())
    return marginals


def action_probabilities(
    q_pi: np.ndarray,
    policies: np.ndarray,
    num_controls: Sequence[int],
    mode: str,
    alpha: float,
    log: LogFloor,
) -> list[np.ndarray]:
    """The distributions a stochastic choice samples from: ``softmax(alpha * ln p)``.

    ``mode="marginal"``: one distribution per factor over its first action (``p`` = action marginal);
    ``mode="full"``: a single distribution over policies (``p = q(pi)``), returned as a one-entry list.
    """
    if mode == "marginal":
        return [softmax(alpha * log.log(m)) for m in action_marginals(q_pi, policies, num_controls)]
    return [softmax(alpha * log.log(q_pi))]


def select_action(
    q_pi: np.ndarray,
    policies: np.ndarray,
    num_controls: Sequence[int],
    mode: str,
    selection: str,
    alpha: float,
    rng: np.random.Generator | None,
    log: LogFloor,
) -> np.ndarray:
    """The action of each factor to take now, ``(F,)`` int64.

    Deterministic: the most probable first action of each factor (``"marginal"``) or the first action
    of the most probable policy (``"full"``); ties go to the lowest index. Stochastic: a draw from
    :func:`action_probabilities` with ``rng``.
    """
    if selection == "deterministic":
        if mode == "marginal":
            return np.array([int(np.argmax(m)) for m in action_marginals(q_pi, policies, num_controls)])
        return policies[int(np.argmax(q_pi)), 0].copy()
    if rng is None:
        raise ValueError("stochastic action selection needs rng, a numpy.random.Generator")
    distributions = action_probabilities(q_pi, policies, num_controls, mode, alpha, log)
    draws = [int(min(np.searchsorted(np.cumsum(p), rng.random() * p.sum(), side="right"), p.size - 1)) for p in distributions]
    if mode == "marginal":
        return np.array(draws, dtype=np.int64)
    return policies[draws[0], 0].copy()
