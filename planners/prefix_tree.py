"""The prefixes of a policy set as a tree: policies that share their first ``t`` actions predict the same
beliefs for ``t`` steps, so a planner (or a model scoring policies) predicts and scores each step once per
distinct prefix.

A policy array is ``(P, L)`` (one action per step) or ``(P, L, F)`` (pymdp's layout: one action per state
factor per step). Level ``t`` of the tree holds the distinct prefixes of length ``t + 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PrefixTree:
    """The distinct prefixes of a policy set, one level per step.

    Attributes:
        parents: per step ``t``, ``(N_t,)``: the node of level ``t - 1`` each node extends (level 0: the
            root, 0).
        actions: per step ``t``, the last action of each node: ``(N_t,)`` for ``(P, L)`` policies,
            ``(N_t, F)`` for ``(P, L, F)`` policies.
        nodes: per step ``t``, ``(P,)``: the node of level ``t`` each policy passes through.
    """

    parents: tuple[np.ndarray, ...]
    actions: tuple[np.ndarray, ...]
    nodes: tuple[np.ndarray, ...]

    @classmethod
    def from_policies(cls, policies: np.ndarray) -> "PrefixTree":
        """The tree of ``policies``, ``(P, L)`` or ``(P, L, F)`` non-negative integers."""
        policies = np.asarray(policies)
        if policies.ndim not in (2, 3) or not np.issubdtype(policies.dtype, np.integer) or policies.size == 0:
            raise ValueError(f"policies must be a non-empty (P, L) or (P, L, F) integer array, "
                             f"got {policies.dtype} {policies.shape}")
        if policies.min() < 0:
            raise ValueError("policies must hold non-negative actions")
        steps = policies if policies.ndim == 3 else policies[:, :, None]
        dims = tuple(int(d) for d in steps.reshape(-1, steps.shape[2]).max(axis=0) + 1)
        span = int(np.prod(dims))
        parents, actions, nodes = [], [], []
        previous = np.zeros(policies.shape[0], dtype=np.int64)
        for t in range(policies.shape[1]):
            joint = np.ravel_multi_index(tuple(steps[:, t, :].T), dims)
            _, first, inverse = np.unique(previous * span + joint, return_index=True, return_inverse=True)
            inverse = inverse.ravel()
            parents.append(previous[first])
            actions.append(np.ascontiguousarray(policies[first, t]))
            nodes.append(inverse)
            previous = inverse
        return cls(tuple(parents), tuple(actions), tuple(nodes))

    @property
    def num_policies(self) -> int:
        return self.nodes[0].size

    @property
    def policy_len(self) -> int:
        return len(self.nodes)

    @property
    def num_nodes(self) -> int:
        return sum(p.size for p in self.parents)
