"""A CSCG as the max-product planner sees it, and bridge planning through that planner.

:class:`CSCGGraph` implements :class:`~planners.protocol.TransitionGraph`: the clones are the states and the
CSCG's actions the actions (it has no STAY). Without pseudocount the graph is the one the data supports,
the transitions of the counts alone, ``T0[a, i, j] = counts[a, i, j] / sum_j counts[a, i, j]``
(:meth:`CSCG.dense_transitions` with ``pseudocount=0``): a transition never seen is impossible rather than
merely unlikely.

:func:`bridge` is :class:`planners.viterbi.ViterbiPlanner` on that graph, ties broken uniformly with the
model's seeded generator (``ties="random"``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planners.protocol import Path
from planners.viterbi import ViterbiPlanner

if TYPE_CHECKING:
    from .model import CSCG


class CSCGGraph:
    """``model``'s transitions as a :class:`~planners.protocol.TransitionGraph` (module docstring).

    Args:
        model: the CSCG (read at each call, so the view follows its growth).
    """

    stay_action = None

    def __init__(self, model: CSCG):
        self.model = model

    @property
    def num_states(self) -> int:
        return self.model.n_states

    @property
    def num_actions(self) -> int:
        return self.model.n_actions

    def transition_graph(self, pseudocount_free: bool = True) -> np.ndarray:
        """``T[a, prev, next]`` ``(n_actions, N, N)``: of the counts alone, or with the model's pseudocount."""
        return self.model.dense_transitions(pseudocount=0.0 if pseudocount_free else None)


def bridge(model: CSCG, belief, targets, max_steps: int = 100) -> Path | None:
    """The most probable shortest path from ``belief`` to any clone in ``targets`` on the counts' graph.

    Args:
        belief: ``(N,)`` non-negative, not all zero (e.g. the filtered belief over clones).
        targets: clone indices to reach (non-empty).
        max_steps: the longest path tried.

    Returns:
        The path, or None when no target is reachable within ``max_steps`` moves. A target that already
        carries belief gives an empty path (``K = 0``).
    """
    planner = ViterbiPlanner(targets, max_steps=max_steps, ties="random")
    return planner.path(CSCGGraph(model), belief, rng=model.rng)
