"""A POMDP as the planners see it: :class:`POMDPPlanningModel` implements :class:`planners.protocol.PlanningModel`.

Planners hold a batch of beliefs ``(N, num_states)`` (linear space, rows normalised) and one action per row,
so the adapter takes a POMDP with one state factor; its actions are that factor's controls. Each protocol
call is one of the POMDP's own:

- ``predict_states(beliefs, actions)``: :meth:`POMDP.predict_states` (``q' = B[:, :, a] q`` per row);
- ``predict_outcomes(beliefs)``: None (the POMDP's scoring predicts the outcomes itself);
- ``score(beliefs, None)``: :meth:`POMDP.score_beliefs` with the adapter's flags, so that a policy's
  ``neg_efe`` summed by a planner is :meth:`POMDP.neg_efe`'s.

The protocol scores a step from its predicted beliefs alone, at no particular step of the policy, so two
things :meth:`POMDP.neg_efe` can score are refused: a ``C`` that varies over the policy's steps, and the
``pB`` novelty (it needs the beliefs before the step too).

It is also a :class:`planners.protocol.TransitionGraph` for the max-product planner:
``transition_graph()`` is ``B`` as ``T[a, prev, next]``, the same with or without ``pseudocount_free`` (a
POMDP's ``B`` carries no prior mass that could be told apart from what was learnt).

``stay_action`` is the first action whose ``B[:, :, a]`` is the identity (None if there is none);
``reverse_actions`` are all -1 (a POMDP does not say which action undoes which).
"""

from __future__ import annotations

import numpy as np

from .model import POMDP


class POMDPPlanningModel:
    """The one-factor ``pomdp`` behind the planners' protocol, scored with pymdp's flags.

    Args:
        pomdp: a :class:`~models.pomdp.model.POMDP` with one state factor.
        use_utility, use_states_info_gain, use_param_info_gain, states_info_gain: as
            :meth:`POMDP.neg_efe`.
    """

    def __init__(self, pomdp: POMDP, *, use_utility: bool = True, use_states_info_gain: bool = True,
                 use_param_info_gain: bool = False, states_info_gain: str = "per_modality"):
        if not isinstance(pomdp, POMDP):
            raise TypeError(f"pomdp must be a POMDP, got {type(pomdp).__name__}")
        if pomdp.num_factors != 1:
            raise ValueError(f"the planners hold one belief array: the POMDP must have 1 state factor, "
                             f"got {pomdp.num_factors}")
        if use_utility and any(np.ndim(c) != 1 for c in pomdp.C):
            raise ValueError("C varies over the policy's steps; the planners' protocol scores a step without "
                             "its index, so C must be (num_obs[m],) per modality")
        if use_param_info_gain and pomdp.pB is not None:
            raise ValueError("the pB novelty needs the belief before each step, which the planners' protocol "
                             "does not pass; score with use_param_info_gain=False or a POMDP without pB")
        self.pomdp = pomdp
        self.flags = {"use_utility": use_utility, "use_states_info_gain": use_states_info_gain,
                      "use_param_info_gain": use_param_info_gain, "states_info_gain": states_info_gain}
        B = pomdp.B[0]
        self.num_states = B.shape[0]
        self.num_actions = B.shape[-1]
        identity = np.eye(self.num_states)
        stays = [a for a in range(self.num_actions) if np.array_equal(B[:, :, a], identity)]
        self.stay_action = stays[0] if stays else None
        self.reverse_actions = (-1,) * self.num_actions

    def transition_graph(self, pseudocount_free: bool = True) -> np.ndarray:
        """``T[a, prev, next]`` ``(num_actions, num_states, num_states)``: ``B[next, prev, a]`` transposed."""
        return np.transpose(self.pomdp.B[0], (2, 1, 0)).copy()

    def predict_states(self, beliefs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, num_states)`` beliefs and ``(N,)`` actions -> ``(N, num_states)``."""
        return self.pomdp.predict_states([beliefs], np.asarray(actions)[:, None])[0]

    def predict_outcomes(self, beliefs: np.ndarray) -> None:
        """None: :meth:`score` predicts the outcomes through the POMDP."""
        return None

    def score(self, beliefs: np.ndarray, outcomes=None) -> np.ndarray:
        """``neg_efe`` of one step for each belief, ``(N,)``."""
        return self.pomdp.score_beliefs([beliefs], **self.flags)
