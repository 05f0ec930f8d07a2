"""The general discrete POMDP on the factor-graph engine, in pymdp's vocabulary.

- :class:`POMDP` (:mod:`models.pomdp.model`): the matrices as engine factors, growth, and every
  computation as a method.
- :class:`Agent` (:mod:`models.pomdp.agent`): the perception-action loop around a POMDP (beliefs,
  history, MMP window, learning, a planner), with pymdp JAX's and legacy pymdp's defaults as presets.
- :func:`rollout` (:mod:`models.pomdp.rollout`): an Agent in a gymnasium environment for a number of steps,
  its beliefs, policy posteriors and actions recorded (:class:`Rollout`).
- :mod:`models.pomdp.inference`: fixed-point iteration, marginal message passing, free energy.
- :mod:`models.pomdp.prediction`: next states under actions, outcomes of states.
- :mod:`models.pomdp.efe`: utility, state information gain, novelty, one step at a time.
- :mod:`models.pomdp.policies`: policy construction, policy posterior, action selection.
- :mod:`models.pomdp.conventions`: pymdp JAX's and legacy pymdp's numerical conventions.
- :mod:`models.pomdp.pymdp_convert`: reading pymdp agents.
- :class:`POMDPPlanningModel` (:mod:`models.pomdp.planning_model`): a POMDP as the planners see it (several
  factors side by side, never flattened).
"""

from .agent import Agent
from .conventions import PYMDP_JAX, PYMDP_LEGACY, Conventions, LogFloor
from .efe import EFETerms
from .model import POMDP
from .planning_model import POMDPPlanningModel
from .policies import construct_policies
from .rollout import Rollout, rollout

__all__ = [
    "Agent",
    "Conventions",
    "EFETerms",
    "LogFloor",
    "POMDP",
    "POMDPPlanningModel",
    "PYMDP_JAX",
    "PYMDP_LEGACY",
    "Rollout",
    "construct_policies",
    "rollout",
]
