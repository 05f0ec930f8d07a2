"""Bridge planning on a CSCG: the most probable action sequence from a belief to any of a set of clones.

The graph planned on is the one the data supports: transitions of the counts alone,
``T0[a, i, j] = counts[a, i, j] / sum_j counts[a, i, j]`` (no pseudocount, so a transition never seen
is impossible rather than merely unlikely). Actions are free: each step takes the best action,
``max_a T0[a, i, j]``.

Max-product forward from the belief, one step at a time through the engine's contraction
(:func:`factorgraph.kernel.contract` under ``MAX``), messages scaled to a maximum of 1, until some target
clone is reachable; then a backtrace picks, at each step, the (action, clone) pair of highest score,
exact ties broken by the model's seeded generator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from factorgraph.kernel import contract
from factorgraph.semiring import MAX

if TYPE_CHECKING:
    from .model import CSCG


class Bridge(NamedTuple):
    """A planned path.

    Attributes:
        actions: ``(K,)`` int64; ``actions[k]`` moves ``states[k]`` to ``states[k + 1]``.
        states: ``(K + 1,)`` int64 clone indices; ``states[0]`` is in the belief's support and
            ``states[-1]`` is a target.
    """

    actions: np.ndarray
    states: np.ndarray


def _pick(scores: np.ndarray, rng: np.random.Generator) -> int:
    """Flat index of the maximum of ``scores``, uniformly among exact ties."""
    best = np.flatnonzero(scores == scores.max())
    return int(best[0] if best.size == 1 else rng.choice(best))


def bridge(model: CSCG, belief, targets, max_steps: int = 100) -> Bridge | None:
    """Plan from ``belief`` to any clone in ``targets`` on the counts' graph (module docstring).

    Args:
        belief: ``(N,)`` non-negative, not all zero (e.g. the filtered belief over clones).
        targets: clone indices to reach (non-empty).
        max_steps: the longest path tried.

    Returns:
        The path, or None when no target is reachable within ``max_steps`` moves. A target that already
        carries belief gives an empty path (``K = 0``).
    """
    n = model.n_states
    belief = np.asarray(belief, dtype=np.float64)
    if belief.shape != (n,):
        raise ValueError(f"belief must have shape ({n},), got {belief.shape}")
    if np.isnan(belief).any() or (belief < 0).any() or belief.sum() <= 0:
        raise ValueError("belief must be non-negative, not NaN, and not all zero")
    targets = np.unique(np.asarray(targets, dtype=np.int64))
    if targets.size == 0 or targets.min() < 0 or targets.max() >= n:
        raise ValueError(f"targets must be a non-empty set of clone indices in [0, {n})")
    if max_steps < 0:
        raise ValueError(f"max_steps must be >= 0, got {max_steps}")
    graph = model.dense_transitions(pseudocount=0.0)  # (A, prev, next)
    best_move = graph.max(axis=0)
    messages = [belief / belief.max()]
    while messages[-1][targets].max() <= 0:
        if len(messages) > max_steps:
            return None
        step = contract(best_move[None], [messages[-1][None], None], keep=1, semiring=MAX)[0]
        if step.max() <= 0:
            return None
        messages.append(step / step.max())
    last = targets[_pick(messages[-1][targets], model.rng)]
    states = [int(last)]
    actions: list[int] = []
    for message in reversed(messages[:-1]):
        scores = message[None, :] * graph[:, :, states[-1]]  # (A, prev)
        action, state = divmod(_pick(scores.ravel(), model.rng), n)
        actions.append(action)
        states.append(state)
    return Bridge(np.array(actions[::-1], dtype=np.int64), np.array(states[::-1], dtype=np.int64))
