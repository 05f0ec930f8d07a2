"""A CSCG's transitions as the max-product planner sees them, and bridge planning through that planner.

:class:`CSCGGraph` implements :class:`~planners.protocol.TransitionGraph`: the clones are the states and the
CSCG's actions the actions (it has no STAY). Without pseudocount the graph is the one the data supports,
the transitions of the counts alone, ``T0[a, i, j] = counts[a, i, j] / sum_j counts[a, i, j]``: a
transition never seen is impossible rather than merely unlikely.

:func:`bridge` is :class:`planners.viterbi.ViterbiPlanner` on such a graph, ties broken uniformly with a
seeded generator (``ties="random"``). Nothing here knows the model class: :meth:`models.cscg.model.CSCG.graph`
builds the graph from its counts and :meth:`~models.cscg.model.CSCG.bridge` calls :func:`bridge`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aifgraph.planners.protocol import Path
from aifgraph.planners.viterbi import ViterbiPlanner


class CSCGGraph:
    """Transitions as a :class:`~planners.protocol.TransitionGraph` (module docstring).

    Args:
        transitions: ``transitions(pseudocount_free)`` returns ``T[a, prev, next]``: of the counts alone when
            ``pseudocount_free``, as ``num_actions`` sparse ``(N, N)`` matrices (memory of the stored counts),
            else with the pseudocount, dense ``(num_actions, N, N)`` (every entry has mass).
        num_states: ``N``.
        num_actions: the number of actions.
    """

    stay_action = None

    def __init__(self, transitions: Callable[[bool], np.ndarray], num_states: int, num_actions: int):
        self._transitions = transitions
        self.num_states = int(num_states)
        self.num_actions = int(num_actions)

    def transition_graph(self, pseudocount_free: bool = True):
        """``T[a, prev, next]``: of the counts alone (sparse matrices), or with the pseudocount (dense)."""
        return self._transitions(pseudocount_free)


def bridge(graph: CSCGGraph, belief, targets, max_steps: int, rng: np.random.Generator) -> Path | None:
    """The most probable shortest path from ``belief`` to any clone in ``targets`` on the counts' graph.

    Args:
        belief: ``(N,)`` non-negative, not all zero (e.g. the filtered belief over clones).
        targets: clone indices to reach (non-empty).
        max_steps: the longest path tried.
        rng: breaks ties between equally good paths.

    Returns:
        The path, or None when no target is reachable within ``max_steps`` moves. A target that already
        carries belief gives an empty path (``K = 0``).
    """
    planner = ViterbiPlanner(targets, max_steps=max_steps, ties="random")
    return planner.path(graph, belief, rng=rng)
