"""The paper's agent: a pose-state-observation model that grows by imagination, planning by expected free energy.

- :mod:`models.navigation.config`: :class:`NavigationConfig`, every hyper-parameter (``PAPER``, ``IMPROVED``,
  ``ROBUST``, ``EXPLORER``).
- :mod:`models.navigation.model`: :class:`PoseStateModel`, the map on the engine (``A_o``, ``A_p``, ``B_s``)
  and its growth.
- :mod:`models.navigation.localisation`: the evidence of an observation and the displaced-agent
  hypothesis (confidence and kidnapping).
- :mod:`models.navigation.displacement`: :class:`DisplacementFilter`, the hypothesis of having been carried,
  kept over the steps (the odds of every offset between the dead-reckoned and the true frame).
- :mod:`models.navigation.pose_tracking`: the posterior over the last steps' poses when moves slip and
  senses err.
- :mod:`models.navigation.planning`: the model as a planner sees it (dense, local).
- :mod:`models.navigation.agent`: :class:`NavigationAgent`, one step = infer, learn, grow, plan, act.
- :mod:`models.navigation.persistence`: :func:`save_map` / :func:`load_map` (``.npz`` + JSON header).

Conventions everywhere: actions ``LEFT, RIGHT, UP, DOWN, STAY = 0..4`` on ``(row, col)`` poses in the
agent's own frame (the start is ``(0, 0)``, UP is row - 1); pymdp's axis order (``A[outcome, state]``,
``B[next, prev, action]``); probabilities in linear space, columns normalised over axis 0.
"""

from .agent import LOST, RELOCALISED, TRACKING, NavigationAgent
from .config import EXPLORER, IMPROVED, PAPER, ROBUST, NavigationConfig
from .displacement import DisplacementFilter
from .model import DOWN, LEFT, MAP_ARRAYS, MOVES, RIGHT, STAY, UP, PoseStateModel
from .persistence import load_map, save_map
from .planning import DensePlanningModel, ScoreTerms, local_view

__all__ = [
    "DOWN",
    "DensePlanningModel",
    "DisplacementFilter",
    "EXPLORER",
    "IMPROVED",
    "LEFT",
    "LOST",
    "MAP_ARRAYS",
    "MOVES",
    "NavigationAgent",
    "NavigationConfig",
    "PAPER",
    "PoseStateModel",
    "RELOCALISED",
    "ROBUST",
    "RIGHT",
    "STAY",
    "ScoreTerms",
    "TRACKING",
    "UP",
    "load_map",
    "local_view",
    "save_map",
]
