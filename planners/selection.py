"""From policy scores to an action: the policy posterior, the first-action marginal, and sharpened sampling.

As pymdp (legacy ``update_posterior_policies`` and ``sample_action(action_selection="stochastic")``):

- ``q(pi) = softmax(gamma * neg_efe)``;
- ``m(a) = sum of q(pi) over the policies whose first action is a``;
- ``P(a) = softmax(alpha * ln(m(a) + 1e-16))``, here restricted to the allowed actions, then sampled with
  the caller's generator.
"""

from __future__ import annotations

import numpy as np

from .protocol import Plan

LOG_FLOOR = 1e-16
"""Added to the first-action marginal before its log (pymdp legacy ``spm_log_single``)."""


def policy_posterior(neg_efe: np.ndarray, gamma: float) -> np.ndarray:
    """``softmax(gamma * neg_efe)`` over policies (linear space, sums to 1)."""
    z = gamma * np.asarray(neg_efe, dtype=np.float64)
    z = np.exp(z - z.max())
    return z / z.sum()


def choose(neg_efe: np.ndarray, first_actions: np.ndarray, allowed: np.ndarray, gamma: float, alpha: float,
           rng: np.random.Generator, num_nodes: int, log_prior: np.ndarray | None = None) -> Plan:
    """The :class:`Plan` for policies with scores ``neg_efe`` ``(P,)`` starting with ``first_actions`` ``(P,)``.

    ``log_prior`` ``(P,)`` (default 0) is added to ``gamma * neg_efe`` in the policy posterior (pymdp's
    ``ln E``, or ``-F`` of MMP's per-policy free energy). The plan's ``policy_posterior`` is over every
    policy; policies whose first action is not allowed are then left out (the rest renormalised).
    """
    num_actions = allowed.size
    logits = gamma * np.asarray(neg_efe, dtype=np.float64)
    if log_prior is not None:
        log_prior = np.asarray(log_prior, dtype=np.float64)
        if log_prior.shape != logits.shape or not np.isfinite(log_prior).all():
            raise ValueError(f"log_prior must be finite with shape {logits.shape}, got {log_prior.shape}")
        logits = logits + log_prior
    every = policy_posterior(logits, 1.0)
    usable = allowed[first_actions]
    neg_efe, first_actions = neg_efe[usable], first_actions[usable]
    q_pi = every[usable] / every[usable].sum()
    marginal = np.bincount(first_actions, weights=q_pi, minlength=num_actions)
    logits = np.where(allowed, alpha * np.log(marginal + LOG_FLOOR), -np.inf)
    probabilities = np.exp(logits - logits.max())
    probabilities /= probabilities.sum()
    best = np.full(num_actions, -np.inf)
    np.maximum.at(best, first_actions, neg_efe)
    best[np.isinf(best)] = np.nan
    action = int(rng.choice(num_actions, p=probabilities))
    return Plan(action, probabilities, marginal, best, int(neg_efe.size), num_nodes, policy_posterior=every)
