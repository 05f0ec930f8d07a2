"""Planners: choose actions by expected free energy (a fixed policy set, a tree search, or sophisticated
inference over predicted observations), by max-product
(the shortest most probable path to target states), or at random.

Planners see a model only through :class:`~planners.protocol.PlanningModel` (the max-product planner through
:class:`~planners.protocol.TransitionGraph`).
"""

from .efe_policies import PolicySetPlanner, corner_policies, policy_neg_efe
from .prefix_tree import PrefixTree
from .efe_tree import TreeSearchPlanner
from .protocol import Path, Plan, Planner, PlanningModel, TransitionGraph
from .random import RandomPlanner
from .selection import policy_posterior
from .sophisticated import ObservationModel, SearchTree, SophisticatedPlanner
from .viterbi import ViterbiPlanner

__all__ = [
    "ObservationModel",
    "Path",
    "Plan",
    "Planner",
    "PlanningModel",
    "PolicySetPlanner",
    "PrefixTree",
    "RandomPlanner",
    "SearchTree",
    "SophisticatedPlanner",
    "TransitionGraph",
    "TreeSearchPlanner",
    "ViterbiPlanner",
    "corner_policies",
    "policy_neg_efe",
    "policy_posterior",
]
