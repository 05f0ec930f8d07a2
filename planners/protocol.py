"""The narrow protocol between planners and models: predict a belief under an action, predict outcomes, score them.

A planner never sees a model's tables. It holds beliefs as a batch ``(N, num_states)`` (linear space, each
row normalised over states) and asks the model three things:

- ``predict_states(beliefs, actions)``: the belief one step later under ``actions[i]`` for row ``i``;
- ``predict_outcomes(beliefs)``: whatever the model needs to score those beliefs (predicted outcomes);
- ``score(beliefs, outcomes)``: the negative expected free energy of one step, ``(N,)`` (larger is better;
  pymdp's ``neg_efe``: utility plus information gain).

A model of several state factors (a mean-field belief, :class:`~models.pomdp.planning_model.POMDPPlanningModel`)
states ``factor_sizes``: a belief row is then the factors' beliefs side by side, each block normalised, and an
action is a joint index over the factors' actions; the planners treat the row and the index as they treat
one factor's (without it, a row is one distribution).

Two optional facts let a planner skip useless sequences; a model that cannot state them gives ``None`` / -1:

- ``stay_action``: an action whose prediction is the identity (the belief does not change), or ``None``.
- ``reverse_actions[a]``: the action that undoes ``a`` (so ``a`` then ``reverse_actions[a]`` returns to the
  same belief when the move was certain), or ``-1``.

A planner that searches the transition structure itself (max-product, :mod:`planners.viterbi`) needs the
model as a graph instead, :class:`TransitionGraph`:

- ``transition_graph(pseudocount_free)``: ``T[a, prev, next]``, dense ``(num_actions, num_states,
  num_states)`` or a list of ``num_actions`` ``scipy.sparse`` ``(num_states, num_states)`` matrices, linear space, each row ``T[a, prev, :]`` normalised over ``next`` or all zero (note the axis
  order: the transpose of pymdp's ``B[next, prev, action]``). With ``pseudocount_free`` only the mass the
  model has actually learnt (or imagined) counts: prior / pseudocount mass is left out before normalising, so
  a transition never learnt has probability 0 rather than a small one. A model of several factors (one
  stating ``factor_sizes``) gives the graph over its joint states, ``prod(factor_sizes)`` of them, instead of
  ``num_states`` (:mod:`planners.viterbi`);
- ``goal_states()`` (optional): the state indices the model itself proposes as targets (e.g. the rooms of a
  goal colour), used when the planner is given no targets by its caller.

A model may implement both protocols (the navigation model's views, :class:`~models.pomdp.planning_model.
POMDPPlanningModel`) or only the graph (the CSCG's, which scores no free energy).

Planners return a :class:`Plan`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class PlanningModel(Protocol):
    """What a planner sees of a model (see the module docstring)."""

    num_states: int
    num_actions: int
    stay_action: int | None
    reverse_actions: tuple[int, ...]

    def predict_states(self, beliefs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, num_states)`` beliefs and ``(N,)`` actions -> ``(N, num_states)`` predicted beliefs."""
        ...

    def predict_outcomes(self, beliefs: np.ndarray):
        """The predicted outcomes of ``(N, num_states)`` beliefs, in a form :meth:`score` accepts."""
        ...

    def score(self, beliefs: np.ndarray, outcomes) -> np.ndarray:
        """Negative expected free energy of one step for each belief, ``(N,)``."""
        ...


@runtime_checkable
class TransitionGraph(Protocol):
    """What a max-product planner sees of a model (see the module docstring)."""

    num_states: int
    num_actions: int
    stay_action: int | None

    def transition_graph(self, pseudocount_free: bool = True) -> np.ndarray:
        """``T[a, prev, next]``, dense ``(num_actions, num_states, num_states)`` or ``num_actions`` sparse
        ``(num_states, num_states)`` matrices, rows normalised over ``next`` or zero."""
        ...


class Path(NamedTuple):
    """A planned path through a model's states.

    Attributes:
        actions: ``(K,)`` int64; ``actions[k]`` moves ``states[k]`` to ``states[k + 1]``.
        states: ``(K + 1,)`` int64 state indices; ``states[0]`` is in the belief's support and ``states[-1]``
            is a target. ``K = 0`` when a target already carries belief.
    """

    actions: np.ndarray
    states: np.ndarray


@dataclass(frozen=True)
class Plan:
    """A planner's decision and what led to it.

    Attributes:
        action: the chosen action.
        action_probabilities: ``(num_actions,)`` the distribution the action was drawn from.
        action_marginal: ``(num_actions,)`` posterior probability of each first action (sum over the
            policies that start with it of ``q(pi)``), before sharpening and masking.
        first_action_neg_efe: ``(num_actions,)`` the best ``neg_efe`` of the policies starting with each
            action; ``nan`` where no policy starts with it.
        num_policies: how many policies were scored.
        num_nodes: how many beliefs were predicted and scored (shared prefixes counted once); for a
            max-product planner, how many messages it computed.
        path: the planned :class:`Path` of a planner that plans one (max-product), else None.
        policy_posterior: ``(P,)`` ``q(pi)`` over every policy of a policy-set planner, before the policies
            whose first action is not allowed are left out (pymdp's ``q_pi``), else None.
    """

    action: int
    action_probabilities: np.ndarray
    action_marginal: np.ndarray
    first_action_neg_efe: np.ndarray
    num_policies: int
    num_nodes: int
    path: Path | None = None
    policy_posterior: np.ndarray | None = None


class Planner(Protocol):
    """Chooses an action for a model and a current belief."""

    def plan(self, model: PlanningModel, belief: np.ndarray, allowed: np.ndarray,
             rng: np.random.Generator) -> Plan:
        """Choose among the actions where ``allowed`` (``(num_actions,)`` bools) is True."""
        ...


def check_plan_inputs(model: PlanningModel, belief, allowed) -> tuple[np.ndarray, np.ndarray]:
    """``belief`` as a normalised ``(num_states,)`` float array (each ``factor_sizes`` block normalised, when
    the model states them, within float64's 1e-8 or the input's own rounding when it is narrower, e.g.
    float32) and ``allowed`` as ``(num_actions,)`` bools."""
    given = np.asarray(belief)
    eps = float(np.finfo(given.dtype).eps) if given.dtype.kind == "f" else 0.0
    belief = given.astype(np.float64)
    if belief.shape != (model.num_states,):
        raise ValueError(f"belief must have shape ({model.num_states},), got {belief.shape}")
    blocks = np.split(belief, np.cumsum(getattr(model, "factor_sizes", (model.num_states,)))[:-1])
    if np.isnan(belief).any() or (belief < 0).any() or any(abs(b.sum() - 1.0) > max(1e-8, b.size * eps) for b in blocks):
        what = "each factor's block must sum to 1" if len(blocks) > 1 else "sum to 1"
        raise ValueError(f"belief must be non-negative and {what}")
    allowed = np.asarray(allowed)
    if allowed.shape != (model.num_actions,) or allowed.dtype != bool:
        raise ValueError(f"allowed must be ({model.num_actions},) bools, got {allowed.dtype} {allowed.shape}")
    if not allowed.any():
        raise ValueError("allowed must permit at least one action")
    return belief, allowed
