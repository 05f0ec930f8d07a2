"""Planners: choose actions by expected free energy (a fixed policy set, or a tree search), or at random.

Planners see a model only through :class:`~planners.protocol.PlanningModel`.
"""

from .efe_policies import PolicySetPlanner, corner_policies, policy_neg_efe
from .prefix_tree import PrefixTree
from .efe_tree import TreeSearchPlanner
from .protocol import Plan, Planner, PlanningModel
from .random import RandomPlanner
from .selection import policy_posterior

__all__ = [
    "Plan",
    "Planner",
    "PlanningModel",
    "PolicySetPlanner",
    "PrefixTree",
    "RandomPlanner",
    "TreeSearchPlanner",
    "corner_policies",
    "policy_neg_efe",
    "policy_posterior",
]
